//! The emulated radio's receive side: a robot's datagrams read from its socket a
//! batch per system call (`recvmmsg` on Linux, one `recv_from` elsewhere) and handed
//! to the firmware one at a time. A step's command and probe reach a robot together:
//! one call reads both and, by reading fewer than it had room for, also tells that
//! nothing more is pending (one system call per robot and step instead of three).

use std::io;
use std::net::SocketAddrV4;

use firmware::hal::Datagram;
use firmware::protocol::MAX_DATAGRAM_LEN;
use mio::net::UdpSocket;

/// Most datagrams one read takes in: as many as one firmware poll handles.
pub const RX_BATCH: usize = firmware::robot::MAX_DATAGRAMS_PER_POLL;

#[cfg(target_os = "linux")]
thread_local! {
    /// `recvmmsg`'s message headers, one set per thread that reads (they hold raw
    /// pointers, so a radio, which moves to the emulator's thread, cannot own them).
    static HEADERS: std::cell::RefCell<nix::sys::socket::MultiHeaders<nix::sys::socket::SockaddrIn>> =
        std::cell::RefCell::new(nix::sys::socket::MultiHeaders::preallocate(RX_BATCH, None));
}

/// Datagrams read and not yet handed out, oldest first. Each keeps its first
/// [`MAX_DATAGRAM_LEN`] bytes (the firmware's buffer) and its whole length, so the
/// firmware still rejects an oversized one as such.
pub(crate) struct RxQueue {
    bufs: Box<[[u8; MAX_DATAGRAM_LEN]; RX_BATCH]>,
    /// Sender and whole length of `bufs[i]`.
    meta: [(SocketAddrV4, usize); RX_BATCH],
    next: usize,
    len: usize,
}

impl Default for RxQueue {
    fn default() -> Self {
        RxQueue {
            bufs: Box::new([[0; MAX_DATAGRAM_LEN]; RX_BATCH]),
            meta: [(SocketAddrV4::new(std::net::Ipv4Addr::UNSPECIFIED, 0), 0); RX_BATCH],
            next: 0,
            len: 0,
        }
    }
}

impl RxQueue {
    /// Nothing left to hand out.
    pub fn is_empty(&self) -> bool {
        self.next == self.len
    }

    /// Forgets what is queued.
    pub fn clear(&mut self) {
        self.next = 0;
        self.len = 0;
    }

    /// The oldest queued datagram, its bytes copied into `buf` (as many as fit).
    pub fn pop(&mut self, buf: &mut [u8]) -> Option<Datagram> {
        if self.is_empty() {
            return None;
        }
        let (from, len) = self.meta[self.next];
        let kept = len.min(MAX_DATAGRAM_LEN).min(buf.len());
        buf[..kept].copy_from_slice(&self.bufs[self.next][..kept]);
        self.next += 1;
        Some(Datagram { from, len })
    }

    /// Replaces the queue with what `socket` holds, up to [`RX_BATCH`] datagrams, in
    /// one system call. Returns how many it read (fewer than `RX_BATCH`: the socket
    /// was empty after them); nothing pending is `WouldBlock`.
    #[cfg(target_os = "linux")]
    pub fn fill(&mut self, socket: &UdpSocket) -> io::Result<usize> {
        use nix::sys::socket::{MsgFlags, recvmmsg};
        use std::io::IoSliceMut;
        use std::os::fd::AsRawFd;

        self.clear();
        // MSG_TRUNC: each length is the datagram's whole length.
        let flags = MsgFlags::MSG_DONTWAIT | MsgFlags::MSG_TRUNC;
        let (bufs, meta, len) = (&mut self.bufs, &mut self.meta, &mut self.len);
        HEADERS.with_borrow_mut(|headers| {
            let mut iovs = bufs.each_mut().map(|b| [IoSliceMut::new(b)]);
            // EAGAIN comes back as `WouldBlock`; a non-blocking read is not interrupted.
            let msgs = recvmmsg(socket.as_raw_fd(), headers, &mut iovs, flags, None)
                .map_err(io::Error::from)?;
            let mut read = 0;
            for msg in msgs {
                read += 1;
                // Bound to an IPv4 address, so every sender is one; skip rather than fail.
                if let Some(from) = msg.address {
                    meta[*len] = (from.into(), msg.bytes);
                    *len += 1;
                }
            }
            Ok(read)
        })
    }

    /// As on Linux, one `recv_from` per datagram.
    #[cfg(not(target_os = "linux"))]
    pub fn fill(&mut self, socket: &UdpSocket) -> io::Result<usize> {
        self.clear();
        let mut whole = vec![0u8; 65_536];
        let mut read = 0;
        while read < RX_BATCH {
            match socket.recv_from(&mut whole) {
                Ok((len, from)) => {
                    read += 1;
                    if let std::net::SocketAddr::V4(from) = from {
                        let kept = len.min(MAX_DATAGRAM_LEN);
                        self.bufs[self.len][..kept].copy_from_slice(&whole[..kept]);
                        self.meta[self.len] = (from, len);
                        self.len += 1;
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) if read == 0 => return Err(e),
                Err(_) => break,
            }
        }
        Ok(read)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair() -> (std::net::UdpSocket, UdpSocket) {
        let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let rx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_nonblocking(true).unwrap();
        tx.connect(rx.local_addr().unwrap()).unwrap();
        (tx, UdpSocket::from_std(rx))
    }

    #[test]
    fn reads_a_batch_in_order_and_keeps_whole_lengths() {
        let (tx, rx) = pair();
        let mut q = RxQueue::default();
        assert_eq!(
            q.fill(&rx).unwrap_err().kind(),
            io::ErrorKind::WouldBlock,
            "nothing pending"
        );
        tx.send(b"first").unwrap();
        tx.send(&[b'x'; MAX_DATAGRAM_LEN + 100]).unwrap();
        tx.send(b"third").unwrap();
        let read = q.fill(&rx).unwrap();
        assert!((1..=3).contains(&read), "{read}");
        let mut got = Vec::new();
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        let sender = tx.local_addr().unwrap();
        loop {
            while let Some(d) = q.pop(&mut buf) {
                assert_eq!(std::net::SocketAddr::V4(d.from), sender);
                got.push((d.len, buf[0]));
            }
            if got.len() == 3 {
                break;
            }
            q.fill(&rx).unwrap();
        }
        assert_eq!(got, [(5, b'f'), (MAX_DATAGRAM_LEN + 100, b'x'), (5, b't')]);
        assert!(q.is_empty());
    }

    #[test]
    fn a_full_batch_leaves_the_rest_for_the_next_read() {
        let (tx, rx) = pair();
        for i in 0..RX_BATCH + 3 {
            tx.send(&[i as u8]).unwrap();
        }
        let mut q = RxQueue::default();
        let mut buf = [0u8; 4];
        let mut got = Vec::new();
        while got.len() < RX_BATCH + 3 {
            let read = q.fill(&rx).unwrap();
            assert!(read <= RX_BATCH);
            while let Some(d) = q.pop(&mut buf) {
                assert_eq!(d.len, 1);
                got.push(buf[0] as usize);
            }
        }
        assert_eq!(got, (0..RX_BATCH + 3).collect::<Vec<_>>());
        assert_eq!(q.fill(&rx).unwrap_err().kind(), io::ErrorKind::WouldBlock);
    }
}
