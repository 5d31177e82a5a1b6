//! Datagrams the bridge decided to send, in order. The state queues the commands
//! while its lock is held; whoever made the change encodes and sends them after
//! releasing it ([`Shared::update`](crate::io::Shared::update)), a few at a time, so
//! the first robots' datagrams are on their way while the last are still being
//! encoded, and the I/O thread takes the robots' replies in meanwhile.

use std::net::{SocketAddr, UdpSocket};

use firmware::Command;
use firmware::protocol::MAX_TX_LEN;

/// Datagrams encoded and handed to the OS at a time (one `sendmmsg` on Linux): a
/// step's first robots do not wait for the last ones' encoding.
pub const SEND_CHUNK: usize = 16;

/// Commands and where each goes.
#[derive(Debug, Default)]
pub(crate) struct Outbox {
    queued: Vec<(SocketAddr, Command)>,
}

impl Outbox {
    /// Queues `command` for `to`.
    pub fn push(&mut self, to: SocketAddr, command: &Command) {
        self.queued.push((to, command.clone()));
    }

    /// Nothing queued.
    pub fn is_empty(&self) -> bool {
        self.queued.is_empty()
    }

    /// The queued datagrams, in order, encoded (`None`: it does not encode).
    #[cfg(test)]
    pub fn datagrams(&self) -> impl Iterator<Item = (SocketAddr, Option<Vec<u8>>)> + '_ {
        self.queued.iter().map(|(to, command)| {
            let mut buf = [0u8; MAX_TX_LEN];
            (
                *to,
                command.encode(&mut buf).ok().map(|n| buf[..n].to_vec()),
            )
        })
    }

    /// Encodes and sends every datagram in order, [`SEND_CHUNK`] at a time; returns
    /// how many did not go (the OS refused them, or they did not encode; each is
    /// skipped, the rest still go).
    pub fn send(&self, socket: &UdpSocket) -> u64 {
        let mut bytes = [[0u8; MAX_TX_LEN]; SEND_CHUNK];
        let mut refused = 0;
        for chunk in self.queued.chunks(SEND_CHUNK) {
            let mut encoded: [(SocketAddr, &[u8]); SEND_CHUNK] = [(chunk[0].0, &[]); SEND_CHUNK];
            let mut n = 0;
            for ((to, command), buf) in chunk.iter().zip(bytes.iter_mut()) {
                match command.encode(buf) {
                    Ok(len) => {
                        encoded[n] = (*to, &buf[..len]);
                        n += 1;
                    }
                    Err(_) => refused += 1,
                }
            }
            refused += send_batch(socket, &encoded[..n]);
        }
        refused
    }
}

/// Sends `datagrams` in order, as the bridge sends a step's batch (many per system
/// call on Linux); returns how many the OS refused (each skipped, the rest still go).
/// Public for the latency benchmark's floor: the same sends without the bridge.
pub fn send_datagrams(socket: &UdpSocket, datagrams: &[(SocketAddr, &[u8])]) -> u64 {
    datagrams
        .chunks(SEND_CHUNK)
        .map(|chunk| send_batch(socket, chunk))
        .sum()
}

/// Sends `datagrams` in order; returns how many the OS refused.
#[cfg(not(target_os = "linux"))]
fn send_batch(socket: &UdpSocket, datagrams: &[(SocketAddr, &[u8])]) -> u64 {
    datagrams
        .iter()
        .filter(|(to, bytes)| socket.send_to(bytes, to).is_err())
        .count() as u64
}

/// Sends `datagrams` in order, many per system call (`sendmmsg`): a step's batch of
/// 200 costs a fraction of 200 `sendto` calls. Returns how many the OS refused (each
/// skipped; the rest still go).
#[cfg(target_os = "linux")]
fn send_batch(socket: &UdpSocket, datagrams: &[(SocketAddr, &[u8])]) -> u64 {
    use rustix::net::addr::SocketAddrArg;
    use rustix::net::{MMsgHdr, SendAncillaryBuffer, SendFlags, sendmmsg};
    use std::io::IoSlice;
    let addrs: Vec<_> = datagrams.iter().map(|(to, _)| to.as_any()).collect();
    let iovs: Vec<[IoSlice<'_>; 1]> = datagrams
        .iter()
        .map(|(_, bytes)| [IoSlice::new(bytes)])
        .collect();
    let mut controls: Vec<SendAncillaryBuffer<'_, '_, '_>> = (0..addrs.len())
        .map(|_| SendAncillaryBuffer::default())
        .collect();
    let mut msgs: Vec<MMsgHdr<'_>> = addrs
        .iter()
        .zip(&iovs)
        .zip(&mut controls)
        .map(|((addr, iov), control)| MMsgHdr::new_with_addr(addr, iov, control))
        .collect();
    let mut refused = 0;
    let mut next = 0;
    while next < msgs.len() {
        match sendmmsg(socket, &mut msgs[next..], SendFlags::empty()) {
            Ok(0) => {
                refused += (msgs.len() - next) as u64;
                break;
            }
            Ok(sent) => next += sent,
            Err(rustix::io::Errno::INTR) => {}
            // The first datagram left was refused: skip it, send the rest.
            Err(_) => {
                refused += 1;
                next += 1;
            }
        }
    }
    refused
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_order_and_round_trips_through_the_firmware_codec() {
        let a: SocketAddr = "127.0.0.1:5000".parse().unwrap();
        let b: SocketAddr = "127.0.0.1:5001".parse().unwrap();
        let mut out = Outbox::default();
        assert!(out.is_empty());
        let v = Command::SetVelocities {
            v_mps: 0.1,
            w_radps: -0.5,
        };
        out.push(a, &v);
        out.push(b, &Command::GetBattVolt);
        out.push(a, &Command::StopAllRobots);
        let got: Vec<(SocketAddr, Command)> = out
            .datagrams()
            .map(|(to, bytes)| (to, Command::parse(&bytes.unwrap()).unwrap()))
            .collect();
        assert_eq!(
            got,
            [
                (a, v),
                (b, Command::GetBattVolt),
                (a, Command::StopAllRobots)
            ]
        );
    }

    #[test]
    fn sends_in_order_over_a_socket_and_skips_only_what_the_os_refuses() {
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        // Room for the whole batch before the test reads it.
        let rx = crate::net::bind_udp("127.0.0.1:0".parse().unwrap()).unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .unwrap();
        let to = rx.local_addr().unwrap();
        // An IPv4 socket cannot send to an IPv6 address: refused, the rest still go.
        let v6: SocketAddr = "[::1]:5000".parse().unwrap();
        let mut out = Outbox::default();
        let sent: Vec<Command> = (0..300)
            .map(|i| Command::SetVelocities {
                v_mps: i as f32 * 1e-3,
                w_radps: 0.0,
            })
            .collect();
        for (i, c) in sent.iter().enumerate() {
            out.push(to, c);
            if i % 100 == 50 {
                out.push(v6, &Command::GetBattVolt);
            }
        }
        assert_eq!(out.send(&tx), 3);
        let mut buf = [0u8; 600];
        let got: Vec<Command> = (0..sent.len())
            .map(|_| {
                let (n, _) = rx.recv_from(&mut buf).unwrap();
                Command::parse(&buf[..n]).unwrap()
            })
            .collect();
        assert_eq!(got, sent);
    }
}
