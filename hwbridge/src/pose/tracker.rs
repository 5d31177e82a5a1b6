//! A motion-capture style feed over UDP: one JSON object per datagram in the
//! Robotarium tracker's `overhead_tracker/all_robot_pose_data` shape, keyed by robot
//! id, as `gritsbot-emu` streams its ground truth:
//!
//! ```json
//! {"3": {"x": 0.1, "y": -0.2, "theta": 1.57, "powerData": 4.0, "charging": false,
//!        "mac": "02:47:52:00:00:00", "t": 12.345}}
//! ```
//!
//! `x`, `y` (m) and `theta` (rad) are required; `mac` and `t` (s, the sender's clock)
//! are optional; other fields are ignored. An entry with a `mac` is keyed by it (the
//! emulator's keys are its own indices, not scene ids), otherwise by its key as the
//! robot id. A datagram that is not such an object, or an entry without finite
//! numbers, is dropped and counted; the rest of the datagram still counts.

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::Instant;

use serde_json::Value;

use super::{PoseKey, PoseObservation, PoseSource, SourceCounters};

/// Largest datagram read (bytes): a tracker frame for 200 robots is about 25 kB.
const MAX_FRAME_LEN: usize = 65_536;

/// The UDP tracker feed.
pub struct TrackerFeed {
    socket: UdpSocket,
    buf: Vec<u8>,
    counters: SourceCounters,
}

impl TrackerFeed {
    /// Binds `listen` (`127.0.0.1:0` in tests).
    pub fn bind(listen: SocketAddr) -> std::io::Result<TrackerFeed> {
        let socket = crate::net::bind_udp(listen)?;
        socket.set_nonblocking(true)?;
        Ok(TrackerFeed {
            socket,
            buf: vec![0; MAX_FRAME_LEN],
            counters: SourceCounters::default(),
        })
    }

    /// Where the feed is received (send the tracker's datagrams here).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }
}

impl PoseSource for TrackerFeed {
    fn name(&self) -> String {
        match self.socket.local_addr() {
            Ok(a) => format!("tracker {a}"),
            Err(_) => "tracker".into(),
        }
    }

    fn poll(&mut self, out: &mut Vec<PoseObservation>) {
        loop {
            match self.socket.recv_from(&mut self.buf) {
                Ok((n, _)) => {
                    let now = Instant::now();
                    self.counters.frames += 1;
                    let before = out.len();
                    self.counters.malformed += parse_tracker_frame(&self.buf[..n], now, out);
                    self.counters.observations += (out.len() - before) as u64;
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                // WouldBlock: nothing more; other errors (ICMP noise) end this poll.
                Err(_) => return,
            }
        }
    }

    fn counters(&self) -> SourceCounters {
        self.counters
    }
}

/// Parses one tracker datagram received at `now` into `out`; returns how many parts
/// were malformed (1 for a datagram that is not an object, else one per bad entry).
pub fn parse_tracker_frame(bytes: &[u8], now: Instant, out: &mut Vec<PoseObservation>) -> u64 {
    let Ok(Value::Object(map)) = serde_json::from_slice::<Value>(bytes) else {
        return 1;
    };
    let mut malformed = 0;
    for (key, entry) in &map {
        match entry_observation(key, entry, now) {
            Some(obs) => out.push(obs),
            None => malformed += 1,
        }
    }
    malformed
}

fn entry_observation(key: &str, entry: &Value, now: Instant) -> Option<PoseObservation> {
    let finite = |name: &str| entry.get(name)?.as_f64().filter(|v| v.is_finite());
    let pose = [finite("x")?, finite("y")?, finite("theta")?];
    let key = match entry.get("mac") {
        Some(Value::String(m)) => PoseKey::Mac(m.parse().ok()?),
        Some(_) => return None,
        None => PoseKey::Id(key.parse().ok()?),
    };
    let source_time_s = match entry.get("t") {
        Some(t) => Some(t.as_f64().filter(|v| v.is_finite())?),
        None => None,
    };
    Some(PoseObservation {
        key,
        pose,
        source_time_s,
        received_at: now,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_tracker_and_emulator_shapes() {
        let now = Instant::now();
        let mut out = Vec::new();
        let bad = parse_tracker_frame(
            br#"{"3": {"x": 0.5, "y": -0.25, "theta": 1.0, "powerData": 4.1, "charging": false},
                 "0": {"x": 1, "y": 2, "theta": 3, "mac": "02:47:52:00:00:00", "t": 1.5}}"#,
            now,
            &mut out,
        );
        assert_eq!(bad, 0);
        assert_eq!(out.len(), 2);
        let mac = "02:47:52:00:00:00".parse().unwrap();
        assert_eq!(out[0].key, PoseKey::Mac(mac));
        assert_eq!(out[0].source_time_s, Some(1.5));
        assert_eq!(out[1].key, PoseKey::Id(3));
        assert_eq!(out[1].pose, [0.5, -0.25, 1.0]);
        assert_eq!(out[1].source_time_s, None);
    }

    #[test]
    fn malformed_parts_are_counted_not_fatal() {
        let now = Instant::now();
        let mut out = Vec::new();
        for junk in [&b"not json"[..], b"[1,2]", b"", b"{\"1\": 5", &[0xff, 0xfe]] {
            assert_eq!(parse_tracker_frame(junk, now, &mut out), 1);
        }
        let bad = parse_tracker_frame(
            br#"{"x": {"x": 0, "y": 0, "theta": 0},
                 "1": {"x": 0, "y": 0},
                 "2": {"x": "0", "y": 0, "theta": 0},
                 "3": {"x": 0, "y": 0, "theta": 0, "mac": 7},
                 "4": {"x": 0, "y": 0, "theta": 0, "t": "now"},
                 "5": {"x": 0, "y": 0, "theta": 0}}"#,
            now,
            &mut out,
        );
        assert_eq!(bad, 5);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].key, PoseKey::Id(5));
    }

    #[test]
    fn polls_a_real_socket() {
        let mut feed = TrackerFeed::bind("127.0.0.1:0".parse().unwrap()).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = feed.local_addr().unwrap();
        tx.send_to(br#"{"1": {"x": 0, "y": 0, "theta": 0, "t": 1}}"#, to)
            .unwrap();
        tx.send_to(b"garbage", to).unwrap();
        let mut out = Vec::new();
        let deadline = Instant::now() + std::time::Duration::from_secs(2);
        while feed.counters().frames < 2 && Instant::now() < deadline {
            feed.poll(&mut out);
        }
        assert_eq!(out.len(), 1);
        assert_eq!(
            feed.counters(),
            SourceCounters {
                frames: 2,
                observations: 1,
                malformed: 1
            }
        );
        assert!(feed.name().starts_with("tracker 127.0.0.1:"));
    }
}
