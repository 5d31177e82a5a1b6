//! UDP sockets with room for bursts: every step, each robot answers at about the
//! same moment, and a busy machine may not run the I/O thread for a few
//! milliseconds; the default receive buffer (about 200 kB, a few hundred small
//! datagrams) would then overflow and drop replies.

use std::net::{SocketAddr, UdpSocket};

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
}
