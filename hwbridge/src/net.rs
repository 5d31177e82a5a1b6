//! UDP sockets with room for bursts: every step, each robot answers at about the
//! same moment, and a busy machine may not run the I/O thread for a few
//! milliseconds; the default receive buffer (about 200 kB, a few hundred small
//! datagrams) would then overflow and drop replies. A burst is read a batch per
//! system call ([`RecvBatch`], `recvmmsg` on Linux), and the I/O thread sleeps on
//! its sockets until one is readable or its next tick is due ([`wait_readable`]).
//!
//! Each datagram carries the moment it arrived: on Linux the kernel's receive
//! timestamp (`SO_TIMESTAMPNS`, as `ping` times its replies), elsewhere the moment
//! it was read. A reply's round trip then ends when the reply reached this host,
//! not when the I/O thread next got a core to read it; the wait in between is
//! reported on its own ([`Datagram::read_delay`]). (Linux turns its receive
//! timestamps on by deferred work when the first socket asks for them; a
//! datagram that arrives before is stamped when it is read.)

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::pose::WaitHandle;

use socket2::{Domain, Protocol, Socket, Type};

/// Receive buffer asked for (bytes); the OS caps it (`net.core.rmem_max`).
pub const RECV_BUFFER_BYTES: usize = 4 << 20;

/// Binds a UDP socket on `addr` with a [`RECV_BUFFER_BYTES`] receive buffer (or
/// what the OS allows), asking for kernel receive timestamps where there are
/// some (Linux).
pub fn bind_udp(addr: SocketAddr) -> std::io::Result<UdpSocket> {
    let socket = Socket::new(Domain::for_address(addr), Type::DGRAM, Some(Protocol::UDP))?;
    // Best effort: a smaller buffer still works.
    let _ = socket.set_recv_buffer_size(RECV_BUFFER_BYTES);
    #[cfg(target_os = "linux")]
    {
        // Best effort too: without them a datagram's arrival is its read.
        let _ = nix::sys::socket::setsockopt(
            &socket,
            nix::sys::socket::sockopt::ReceiveTimestampns,
            &true,
        );
    }
    socket.bind(&addr.into())?;
    Ok(socket.into())
}

/// A kernel timestamp further back than this from its read is taken as a clock
/// step (the timestamps are wall-clock time), and the read time is used instead.
pub const MAX_TIMESTAMP_AGE: Duration = Duration::from_secs(5);

/// One datagram of the last [`RecvBatch::read`].
#[derive(Debug, Clone, Copy)]
pub struct Datagram<'a> {
    pub bytes: &'a [u8],
    pub from: SocketAddr,
    /// When it reached this host (the kernel's timestamp), or when it was read.
    pub arrived: Instant,
    /// When it was read.
    pub read: Instant,
}

impl Datagram<'_> {
    /// How long it waited in the socket before it was read.
    #[must_use]
    pub fn read_delay(&self) -> Duration {
        self.read.saturating_duration_since(self.arrived)
    }
}

/// The instant a datagram stamped at wall-clock `stamp` arrived, given that it was
/// read at `read` (wall clock `read_wall`); `read` where the stamp is implausible
/// (later than the read, or older than [`MAX_TIMESTAMP_AGE`]).
#[must_use]
pub fn arrival_instant(
    stamp: std::time::SystemTime,
    read: Instant,
    read_wall: std::time::SystemTime,
) -> Instant {
    match read_wall.duration_since(stamp) {
        Ok(ago) if ago <= MAX_TIMESTAMP_AGE => read.checked_sub(ago).unwrap_or(read),
        _ => read,
    }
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
    /// Sender, kept length and arrival of `bufs[i]`, for the datagrams of the
    /// last read.
    meta: Vec<(SocketAddr, usize, Instant)>,
    /// When the last read was.
    read_at: Instant,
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
            read_at: Instant::now(),
            #[cfg(target_os = "linux")]
            headers: nix::sys::socket::MultiHeaders::preallocate(
                RECV_BATCH,
                Some(nix::cmsg_space!(nix::sys::time::TimeSpec)),
            ),
        }
    }

    /// Reads what `socket` holds, up to [`RECV_BATCH`] datagrams, without waiting
    /// (`recvmmsg`); returns how many. Nothing pending is `WouldBlock`; an ICMP
    /// error from an earlier send comes back once as an error.
    #[cfg(target_os = "linux")]
    pub fn read(&mut self, socket: &UdpSocket) -> std::io::Result<usize> {
        use nix::sys::socket::{ControlMessageOwned, MsgFlags, recvmmsg};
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
        self.read_at = Instant::now();
        let read_wall = std::time::SystemTime::now();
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
            let stamp = msg.cmsgs().ok().and_then(|mut cmsgs| {
                cmsgs.find_map(|c| match c {
                    ControlMessageOwned::ScmTimestampns(ts) => Some(
                        std::time::UNIX_EPOCH
                            + Duration::new(
                                u64::try_from(ts.tv_sec()).ok()?,
                                u32::try_from(ts.tv_nsec()).ok()?,
                            ),
                    ),
                    _ => None,
                })
            });
            let arrived = stamp.map_or(self.read_at, |s| {
                arrival_instant(s, self.read_at, read_wall)
            });
            // A sender is always an IP address on a UDP socket; skip rather than fail.
            if let Some(from) = from {
                self.meta
                    .push((from, msg.bytes.min(MAX_REPORT_LEN), arrived));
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
        self.read_at = Instant::now();
        self.meta.push((from, n, self.read_at));
        Ok(1)
    }

    /// The datagrams of the last read, in order.
    pub fn datagrams(&self) -> impl Iterator<Item = Datagram<'_>> {
        self.meta
            .iter()
            .zip(self.bufs.iter())
            .map(|(&(from, n, arrived), buf)| Datagram {
                bytes: &buf[..n],
                from,
                arrived,
                read: self.read_at,
            })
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
            for d in batch.datagrams() {
                assert_eq!(d.from, tx.local_addr().unwrap());
                assert!(d.arrived <= d.read);
                got.push(d.bytes.to_vec());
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

    #[test]
    fn a_datagram_keeps_the_moment_it_arrived_not_the_moment_it_was_read() {
        let rx = bind_udp("127.0.0.1:0".parse().unwrap()).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut batch = RecvBatch::new();
        // Linux switches its receive timestamps on by deferred work when the
        // first socket asks: until then a datagram is stamped when it is read.
        // Wait (at most 10 tries) until one is stamped on arrival.
        for _ in 0..10 {
            tx.send_to(b"warm", rx.local_addr().unwrap()).unwrap();
            std::thread::sleep(Duration::from_millis(10));
            assert_eq!(batch.read(&rx).unwrap(), 1);
            if batch.datagrams().next().unwrap().read_delay() >= Duration::from_millis(5) {
                break;
            }
        }
        let before = Instant::now();
        tx.send_to(b"late", rx.local_addr().unwrap()).unwrap();
        let sent = Instant::now();
        std::thread::sleep(Duration::from_millis(40));
        assert_eq!(batch.read(&rx).unwrap(), 1);
        let d = batch.datagrams().next().unwrap();
        assert_eq!(d.bytes, b"late");
        if cfg!(target_os = "linux") {
            // The kernel stamped it on arrival, within the send call (the clocks
            // are read separately: allow 2 ms).
            assert!(d.arrived + Duration::from_millis(2) >= before, "{d:?}");
            assert!(d.arrived <= sent + Duration::from_millis(2), "{d:?}");
            assert!(d.read_delay() >= Duration::from_millis(35), "{d:?}");
        } else {
            assert_eq!(d.arrived, d.read);
        }
    }

    #[test]
    fn implausible_timestamps_fall_back_to_the_read() {
        use std::time::SystemTime;
        let read = Instant::now();
        let wall = SystemTime::now();
        let ms = Duration::from_millis;
        assert_eq!(arrival_instant(wall - ms(10), read, wall), read - ms(10));
        assert_eq!(arrival_instant(wall, read, wall), read);
        // Stamped after the read (the wall clock stepped back), or too long ago
        // (it stepped forward): the read time.
        assert_eq!(arrival_instant(wall + ms(10), read, wall), read);
        let old = wall - MAX_TIMESTAMP_AGE - ms(1);
        assert_eq!(arrival_instant(old, read, wall), read);
    }
}
