//! The standalone bridge's command input: another process (a controller, a replay
//! of a recording) sends one JSON object per UDP datagram,
//!
//! ```json
//! {"step": 12, "commands": {"3": [0.1, 0.0], "5": [0.05, -0.3]}}
//! ```
//!
//! with commands `[v_mps, omega_radps]` keyed by robot id. Only the newest step
//! counts: a datagram whose step is not newer than the last one taken is dropped
//! (reordered or repeated), and so is a malformed one; both are counted.

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use serde::Deserialize;

/// One step's commands.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandBatch {
    /// The sender's step number.
    pub step: u64,
    /// `(robot id, [v_mps, omega_radps])`, sorted by id.
    pub commands: Vec<(u32, [f64; 2])>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire {
    step: u64,
    commands: std::collections::BTreeMap<String, [f64; 2]>,
}

/// Parses one datagram; `None` if it is not a batch (ids must be numbers, values
/// finite).
#[must_use]
pub fn parse_batch(bytes: &[u8]) -> Option<CommandBatch> {
    let wire: Wire = serde_json::from_slice(bytes).ok()?;
    let mut commands = Vec::with_capacity(wire.commands.len());
    for (k, u) in wire.commands {
        if !u.iter().all(|v| v.is_finite()) {
            return None;
        }
        commands.push((k.parse().ok()?, u));
    }
    commands.sort_by_key(|c| c.0);
    Some(CommandBatch {
        step: wire.step,
        commands,
    })
}

/// The encoded form of a batch (what a sender writes).
#[must_use]
pub fn encode_batch(batch: &CommandBatch) -> String {
    let map: std::collections::BTreeMap<String, [f64; 2]> = batch
        .commands
        .iter()
        .map(|(id, u)| (id.to_string(), *u))
        .collect();
    serde_json::json!({"step": batch.step, "commands": map}).to_string()
}

/// The UDP command input.
pub struct CommandInput {
    socket: UdpSocket,
    buf: Vec<u8>,
    last_step: Option<u64>,
    /// Datagrams dropped as malformed.
    pub malformed: u64,
    /// Batches dropped because a newer step was already taken.
    pub stale: u64,
}

impl CommandInput {
    /// Binds `listen`.
    pub fn bind(listen: SocketAddr) -> std::io::Result<CommandInput> {
        Ok(CommandInput {
            socket: UdpSocket::bind(listen)?,
            buf: vec![0; 65_536],
            last_step: None,
            malformed: 0,
            stale: 0,
        })
    }

    /// Where to send batches.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Waits up to `timeout` for a datagram, then takes everything queued; returns
    /// the newest batch, if any arrived that is newer than the last one taken.
    pub fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<CommandBatch>> {
        self.socket
            .set_read_timeout(Some(timeout.max(Duration::from_micros(1))))?;
        let mut newest: Option<CommandBatch> = None;
        loop {
            match self.socket.recv_from(&mut self.buf) {
                Ok((n, _)) => match parse_batch(&self.buf[..n]) {
                    None => self.malformed += 1,
                    Some(b) if self.last_step.is_some_and(|l| b.step <= l) => self.stale += 1,
                    Some(b) => {
                        if newest.as_ref().is_some_and(|n| n.step >= b.step) {
                            self.stale += 1;
                        } else if newest.replace(b).is_some() {
                            // Two new batches queued: only the newest counts.
                            self.stale += 1;
                        }
                    }
                },
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
            self.socket.set_nonblocking(true)?;
        }
        self.socket.set_nonblocking(false)?;
        if let Some(n) = &newest {
            self.last_step = Some(n.step);
        }
        Ok(newest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_round_trip_and_junk_is_rejected() {
        let b = CommandBatch {
            step: 7,
            commands: vec![(2, [0.1, -0.5]), (10, [0.0, 0.0])],
        };
        assert_eq!(parse_batch(encode_batch(&b).as_bytes()), Some(b));
        for junk in [
            &b"{}"[..],
            b"{\"step\": -1, \"commands\": {}}",
            b"{\"step\": 1, \"commands\": {\"x\": [0, 0]}}",
            b"{\"step\": 1, \"commands\": {\"1\": [0]}}",
            b"{\"step\": 1, \"commands\": {}, \"extra\": 1}",
            b"\xff",
        ] {
            assert_eq!(parse_batch(junk), None, "{junk:?}");
        }
    }

    #[test]
    fn only_the_newest_step_counts() {
        let mut input = CommandInput::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = input.local_addr().unwrap();
        let send = |step| {
            let b = CommandBatch {
                step,
                commands: vec![(1, [step as f64, 0.0])],
            };
            tx.send_to(encode_batch(&b).as_bytes(), to).unwrap();
        };
        send(5);
        send(3);
        send(6);
        tx.send_to(b"junk", to).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let b = input.recv(Duration::from_millis(200)).unwrap().unwrap();
        assert_eq!(b.step, 6);
        assert_eq!(input.malformed, 1);
        // 3 is older than 5; 5 was superseded by 6 in the same drain.
        assert_eq!(input.stale, 2);
        send(4);
        assert_eq!(input.recv(Duration::from_millis(100)).unwrap(), None);
        assert_eq!(input.stale, 3);
    }
}
