//! UDP sockets with room for bursts: every step, each robot answers at about the
//! same moment, and a busy machine may not run the I/O thread for a few
//! milliseconds; the default receive buffer (about 200 kB, a few hundred small
//! datagrams) would then overflow and drop replies. A burst is read a batch per
//! system call ([`RecvBatch`], `recvmmsg` on Linux), and the I/O thread sleeps on
//! its sockets until one is readable or its next tick is due ([`wait_readable`]).

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use crate::pose::WaitHandle;

use socket2::{Domain, Protocol, Socket, Type};

/// Receive buffer asked for (bytes); the OS caps it (`net.core.rmem_max`).
pub const RECV_BUFFER_BYTES: usize = 4 << 20;

/// Binds a UDP socket on `addr` with a [`RECV_BUFFER_BYTES`] receive buffer (or
/// what the OS allows).
pub fn bind_udp(addr: SocketAddr) -> std::io::Result<UdpSocket> {
    let socket = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP))?;
    // Best effort: a smaller buffer still works.
    let _ = socket.set_recv_buffer_size(RECV_BUFFER_BYTES);
    socket.bind(&addr.into())?;
    Ok(socket.into())
}

/// Longest datagram the bridge reads (bytes): reports are at most 512 bytes, a longer
/// datagram is cut and fails to parse (it is counted as malformed).
pub const MAX_REPORT_LEN: usize = 2048;
/// Most datagrams one read takes in.
pub const RECV_BATCH: usize = 32;

/// Buffers for reading up to [`RECV_BATCH`] datagrams in one system call. The
/// socket stays blocking (the caller's sends share it): reads ask not to wait.
pub struct RecvBatch {
    bufs: Box<[[u8; MAX_REPORT_LEN]; RECV_BATCH]>,
    /// Sender and kept length of `bufs[i]`, for the datagrams of the last read.
    meta: Vec<(SocketAddr, usize)>,
    #[cfg(target_os = "linux")]
    headers: nix::sys::socket::MultiHeaders<nix::sys::socket::SockaddrStorage>,
}

impl RecvBatch {
    /// Empty buffers.
    #[must_use]
    pub fn new() -> RecvBatch {
        RecvBatch {
            bufs: Box::new([[0; MAX_REPORT_LEN]; RECV_BATCH]),
            meta: Vec::with_capacity(RECV_BATCH),
            #[cfg(target_os = "linux")]
            headers: nix::sys::socket::MultiHeaders::preallocate(RECV_BATCH, None),
        }
    }

    /// Reads what `socket` holds, up to [`RECV_BATCH`] datagrams, without waiting
    /// (`recvmmsg`); returns how many. Nothing pending is `WouldBlock`; an ICMP
    /// error from an earlier send comes back once as an error.
    #[cfg(target_os = "linux")]
    pub fn read(&mut self, socket: &UdpSocket) -> std::io::Result<usize> {
        use nix::sys::socket::{MsgFlags, recvmmsg};
        use std::io::IoSliceMut;
        use std::os::fd::AsRawFd;
        self.meta.clear();
        let mut iovs = self.bufs.each_mut().map(|b| [IoSliceMut::new(b)]);
        let msgs = recvmmsg(
            socket.as_raw_fd(),
            &mut self.headers,
            &mut iovs,
            MsgFlags::MSG_DONTWAIT,
            None,
        )
        .map_err(std::io::Error::from)?;
        let mut read = 0;
        for msg in msgs {
            read += 1;
            let from = msg.address.and_then(|a| {
                a.as_sockaddr_in()
                    .map(|v4| SocketAddr::from(std::net::SocketAddrV4::from(*v4)))
                    .or_else(|| {
                        a.as_sockaddr_in6()
                            .map(|v6| SocketAddr::from(std::net::SocketAddrV6::from(*v6)))
                    })
            });
            // A sender is always an IP address on a UDP socket; skip rather than fail.
            if let Some(from) = from {
                self.meta.push((from, msg.bytes.min(MAX_REPORT_LEN)));
            }
        }
        Ok(read)
    }

    /// As on Linux, one `recv_from` per datagram (the socket's read timeout bounds
    /// each, it was readable a moment ago).
    #[cfg(not(target_os = "linux"))]
    pub fn read(&mut self, socket: &UdpSocket) -> std::io::Result<usize> {
        self.meta.clear();
        let (n, from) = socket.recv_from(&mut self.bufs[0])?;
        self.meta.push((from, n));
        Ok(1)
    }

    /// The datagrams of the last read, in order.
    pub fn datagrams(&self) -> impl Iterator<Item = (&[u8], SocketAddr)> {
        self.meta
            .iter()
            .zip(self.bufs.iter())
            .map(|(&(from, n), buf)| (&buf[..n], from))
    }
}

impl Default for RecvBatch {
    fn default() -> Self {
        RecvBatch::new()
    }
}

/// Sleeps until `socket` or `other` is readable or `timeout` passes (`poll`);
/// returns whether each is readable (interrupted: neither).
#[cfg(unix)]
pub fn wait_readable(
    socket: &UdpSocket,
    other: Option<WaitHandle<'_>>,
    timeout: Duration,
) -> (bool, bool) {
    use rustix::event::{PollFd, PollFlags, Timespec, poll};
    let timeout = Timespec {
        tv_sec: timeout.as_secs().try_into().unwrap_or(i64::MAX),
        tv_nsec: timeout.subsec_nanos().into(),
    };
    let mut one;
    let mut two;
    let fds: &mut [PollFd<'_>] = match other {
        Some(fd) => {
            two = [
                PollFd::new(socket, PollFlags::IN),
                PollFd::from_borrowed_fd(fd, PollFlags::IN),
            ];
            &mut two
        }
        None => {
            one = [PollFd::new(socket, PollFlags::IN)];
            &mut one
        }
    };
    if poll(fds, Some(&timeout)).is_err() {
        return (false, false);
    }
    // An error (ICMP from an earlier send) also wakes it: the read reports it.
    let ready = |fd: &PollFd<'_>| fd.revents().intersects(PollFlags::IN | PollFlags::ERR);
    (ready(&fds[0]), fds.get(1).is_some_and(ready))
}

/// Elsewhere: waits on `socket` alone, at most `timeout` (its read timeout and a
/// peek); `other` counts as readable, for its owner to poll.
#[cfg(not(unix))]
pub fn wait_readable(
    socket: &UdpSocket,
    _other: Option<WaitHandle<'_>>,
    timeout: Duration,
) -> (bool, bool) {
    let _ = socket.set_read_timeout(Some(timeout.max(Duration::from_micros(1))));
    (socket.peek_from(&mut [0u8; 1]).is_ok(), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binds_with_a_larger_buffer() {
        let s = bind_udp("127.0.0.1:0".parse().unwrap()).unwrap();
        assert_ne!(s.local_addr().unwrap().port(), 0);
        let size = Socket::from(s).recv_buffer_size().unwrap();
        assert!(size > 212_992, "{size}");
    }

    #[test]
    fn reads_a_burst_in_batches_in_order() {
        let rx = bind_udp("127.0.0.1:0".parse().unwrap()).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = rx.local_addr().unwrap();
        let mut batch = RecvBatch::new();
        assert_eq!(
            batch.read(&rx).unwrap_err().kind(),
            std::io::ErrorKind::WouldBlock
        );
        let sent = RECV_BATCH + 5;
        for i in 0..sent {
            tx.send_to(format!("{i}").as_bytes(), to).unwrap();
        }
        tx.send_to(&[b'x'; MAX_REPORT_LEN + 10], to).unwrap();
        let mut got = Vec::new();
        while got.len() <= sent {
            let (readable, _) = wait_readable(&rx, None, Duration::from_secs(2));
            assert!(readable);
            let read = batch.read(&rx).unwrap();
            assert!((1..=RECV_BATCH).contains(&read));
            for (bytes, from) in batch.datagrams() {
                assert_eq!(from, tx.local_addr().unwrap());
                got.push(bytes.to_vec());
            }
        }
        let want: Vec<Vec<u8>> = (0..sent).map(|i| format!("{i}").into_bytes()).collect();
        assert_eq!(got[..sent], want[..]);
        // A longer datagram is cut to the buffer.
        assert_eq!(got[sent], vec![b'x'; MAX_REPORT_LEN]);
        // Nothing left: the wait times out.
        let t0 = std::time::Instant::now();
        assert!(!wait_readable(&rx, None, Duration::from_millis(20)).0);
        assert!(t0.elapsed() >= Duration::from_millis(15));
    }
}
