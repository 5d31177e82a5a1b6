//! Datagrams the bridge decided to send, encoded and in order. The state queues
//! them while its lock is held; whoever made the change sends them after releasing
//! it ([`Shared::update`](crate::io::Shared::update)), so the I/O thread takes the
//! robots' replies in while a step's batch is still going out.

use std::net::{SocketAddr, UdpSocket};
use std::ops::Range;

use firmware::Command;
use firmware::protocol::MAX_TX_LEN;

/// Encoded datagrams and where each goes.
#[derive(Debug, Default)]
pub(crate) struct Outbox {
    bytes: Vec<u8>,
    datagrams: Vec<(SocketAddr, Range<usize>)>,
}

impl Outbox {
    /// Queues `command` for `to`; false if it does not encode (nothing queued).
    pub fn push(&mut self, to: SocketAddr, command: &Command) -> bool {
        let mut buf = [0u8; MAX_TX_LEN];
        let Ok(n) = command.encode(&mut buf) else {
            return false;
        };
        let start = self.bytes.len();
        self.bytes.extend_from_slice(&buf[..n]);
        self.datagrams.push((to, start..start + n));
        true
    }

    /// Nothing queued.
    pub fn is_empty(&self) -> bool {
        self.datagrams.is_empty()
    }

    /// The queued datagrams, in order.
    pub fn datagrams(&self) -> impl Iterator<Item = (SocketAddr, &[u8])> {
        self.datagrams
            .iter()
            .map(|(to, r)| (*to, &self.bytes[r.clone()]))
    }

    /// Sends every datagram in order; returns how many the OS refused.
    pub fn send(&self, socket: &UdpSocket) -> u64 {
        self.datagrams()
            .filter(|(to, bytes)| socket.send_to(bytes, to).is_err())
            .count() as u64
    }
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
        assert!(out.push(a, &v));
        assert!(out.push(b, &Command::GetBattVolt));
        assert!(out.push(a, &Command::StopAllRobots));
        let got: Vec<(SocketAddr, Command)> = out
            .datagrams()
            .map(|(to, bytes)| (to, Command::parse(bytes).unwrap()))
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
}
