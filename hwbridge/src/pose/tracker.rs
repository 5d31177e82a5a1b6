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

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::time::Instant;

use serde::de::{Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};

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

    #[cfg(unix)]
    fn wait_handle(&self) -> Option<super::WaitHandle<'_>> {
        use std::os::fd::AsFd;
        Some(self.socket.as_fd())
    }
}

/// Parses one tracker datagram received at `now` into `out`; returns how many parts
/// were malformed (1 for a datagram that is not an object, else one per bad entry).
/// Entries come out in the order of their keys' text.
///
/// The datagram is read in one pass into borrowed fields, not into a
/// `serde_json::Value` tree: a 100-robot frame is read on the I/O thread every
/// step, between the robots' replies.
pub fn parse_tracker_frame(bytes: &[u8], now: Instant, out: &mut Vec<PoseObservation>) -> u64 {
    let Ok(Frame(entries)) = serde_json::from_slice::<Frame>(bytes) else {
        return 1;
    };
    let mut malformed = 0;
    for (key, entry) in &entries {
        match entry_observation(key, entry, now) {
            Some(obs) => out.push(obs),
            None => malformed += 1,
        }
    }
    malformed
}

fn entry_observation(key: &str, entry: &Entry, now: Instant) -> Option<PoseObservation> {
    let Entry::Object {
        x,
        y,
        theta,
        mac,
        t,
    } = entry
    else {
        return None;
    };
    let finite = |f: &Option<Field>| match f {
        Some(Field::Number(v)) if v.is_finite() => Some(*v),
        _ => None,
    };
    let pose = [finite(x)?, finite(y)?, finite(theta)?];
    let key = match mac {
        Some(Field::Text(m)) => PoseKey::Mac(m.parse().ok()?),
        Some(_) => return None,
        None => PoseKey::Id(key.parse().ok()?),
    };
    let source_time_s = match t {
        Some(_) => Some(finite(t)?),
        None => None,
    };
    Some(PoseObservation {
        key,
        pose,
        source_time_s,
        received_at: now,
    })
}

/// A tracker datagram: its entries by key (a repeated key: the last one counts).
struct Frame<'a>(BTreeMap<Cow<'a, str>, Entry<'a>>);

/// One entry: the fields the bridge reads (others are skipped), or not an object.
enum Entry<'a> {
    Object {
        x: Option<Field<'a>>,
        y: Option<Field<'a>>,
        theta: Option<Field<'a>>,
        mac: Option<Field<'a>>,
        t: Option<Field<'a>>,
    },
    NotAnObject,
}

/// A field's value as far as the bridge cares: a number, a string, or anything else.
enum Field<'a> {
    Number(f64),
    Text(Cow<'a, str>),
    Other,
}

/// A map key, borrowed from the datagram unless it has escapes.
struct Key<'a>(Cow<'a, str>);

impl<'de> Deserialize<'de> for Frame<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Frame<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object of robot entries")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Frame<'de>, A::Error> {
                let mut entries = BTreeMap::new();
                while let Some(Key(key)) = map.next_key()? {
                    entries.insert(key, map.next_value()?);
                }
                Ok(Frame(entries))
            }
        }
        d.deserialize_map(V)
    }
}

impl<'de> Deserialize<'de> for Entry<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Entry<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Entry<'de>, A::Error> {
                let (mut x, mut y, mut theta, mut mac, mut t) = (None, None, None, None, None);
                while let Some(Key(key)) = map.next_key()? {
                    let slot = match key.as_ref() {
                        "x" => &mut x,
                        "y" => &mut y,
                        "theta" => &mut theta,
                        "mac" => &mut mac,
                        "t" => &mut t,
                        _ => {
                            map.next_value::<IgnoredAny>()?;
                            continue;
                        }
                    };
                    *slot = Some(map.next_value()?);
                }
                Ok(Entry::Object {
                    x,
                    y,
                    theta,
                    mac,
                    t,
                })
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Entry<'de>, A::Error> {
                while seq.next_element::<IgnoredAny>()?.is_some() {}
                Ok(Entry::NotAnObject)
            }
            fn visit_bool<E>(self, _: bool) -> Result<Entry<'de>, E> {
                Ok(Entry::NotAnObject)
            }
            fn visit_i64<E>(self, _: i64) -> Result<Entry<'de>, E> {
                Ok(Entry::NotAnObject)
            }
            fn visit_u64<E>(self, _: u64) -> Result<Entry<'de>, E> {
                Ok(Entry::NotAnObject)
            }
            fn visit_f64<E>(self, _: f64) -> Result<Entry<'de>, E> {
                Ok(Entry::NotAnObject)
            }
            fn visit_str<E>(self, _: &str) -> Result<Entry<'de>, E> {
                Ok(Entry::NotAnObject)
            }
            fn visit_unit<E>(self) -> Result<Entry<'de>, E> {
                Ok(Entry::NotAnObject)
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for Field<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Field<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("any JSON value")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Field<'de>, E> {
                Ok(Field::Number(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Field<'de>, E> {
                Ok(Field::Number(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Field<'de>, E> {
                Ok(Field::Number(v as f64))
            }
            fn visit_borrowed_str<E>(self, v: &'de str) -> Result<Field<'de>, E> {
                Ok(Field::Text(Cow::Borrowed(v)))
            }
            fn visit_str<E>(self, v: &str) -> Result<Field<'de>, E> {
                Ok(Field::Text(Cow::Owned(v.to_owned())))
            }
            fn visit_bool<E>(self, _: bool) -> Result<Field<'de>, E> {
                Ok(Field::Other)
            }
            fn visit_unit<E>(self) -> Result<Field<'de>, E> {
                Ok(Field::Other)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Field<'de>, A::Error> {
                while seq.next_element::<IgnoredAny>()?.is_some() {}
                Ok(Field::Other)
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Field<'de>, A::Error> {
                while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
                Ok(Field::Other)
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for Key<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a key")
            }
            fn visit_borrowed_str<E>(self, v: &'de str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Borrowed(v)))
            }
            fn visit_str<E>(self, v: &str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(v.to_owned())))
            }
        }
        d.deserialize_str(V)
    }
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

    /// The reader as it was, over `serde_json::Value`: the fast one must agree.
    fn reference(bytes: &[u8], now: Instant, out: &mut Vec<PoseObservation>) -> u64 {
        use serde_json::Value;
        let Ok(Value::Object(map)) = serde_json::from_slice::<Value>(bytes) else {
            return 1;
        };
        let mut malformed = 0;
        for (key, entry) in &map {
            let obs = (|| {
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
            })();
            match obs {
                Some(obs) => out.push(obs),
                None => malformed += 1,
            }
        }
        malformed
    }

    #[test]
    fn agrees_with_a_reader_over_json_values() {
        let now = Instant::now();
        let frame = gritsbot_emu::TruthFrame {
            t_secs: 12.5,
            robots: (0..100)
                .map(|id| gritsbot_emu::TruthSample {
                    id,
                    mac: gritsbot_emu::mac_for_index(id),
                    x_m: -1.25 + id as f64 * 0.01,
                    y_m: 0.75,
                    theta_rad: -2.5,
                    power_data_volts: 4.05,
                    charging: id % 3 == 0,
                })
                .collect(),
        }
        .to_json();
        let cases: Vec<&[u8]> = vec![
            frame.as_bytes(),
            br#"{"1": {"x": 0, "y": 0, "theta": 0, "mac": null}}"#,
            br#"{"1": {"x": 0, "y": 0, "theta": 0, "t": null}}"#,
            br#"{"1": {"x": null, "y": 0, "theta": 0}}"#,
            br#"{"1": [1, 2], "2": "x", "3": null, "4": true, "5": 1.5}"#,
            br#"{"1": {"x": 1e3, "y": -0, "theta": 18446744073709551615, "extra": {"a": [1, {"b": 2}]}}}"#,
            br#"{"1": {"x": 1, "y": 2, "theta": 3}, "1": {"x": 4, "y": 5, "theta": 6}}"#,
            br#"{"1": {"x": 1, "y": 2, "theta": 3, "x": 7}}"#,
            br#"{"1": {"x": 1, "y": 2, "theta": 3, "mac": "02:47:52:00:00:09"}}"#,
            br#"{"-1": {"x": 1, "y": 2, "theta": 3}, "4294967296": {"x": 1, "y": 2, "theta": 3}}"#,
            br#"{"1": {"x": 1, "y": 2, "theta": 3, "mac": "02:47:52:00:00"}}"#,
            br#"{}"#,
            br#"{"1": {"x": 1e999, "y": 2, "theta": 3}}"#,
        ];
        for case in cases {
            let (mut fast, mut slow) = (Vec::new(), Vec::new());
            let bad = parse_tracker_frame(case, now, &mut fast);
            let text = String::from_utf8_lossy(case);
            assert_eq!(bad, reference(case, now, &mut slow), "{text}");
            assert_eq!(fast, slow, "{text}");
        }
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
