//! Ground truth: where every robot really is, as a motion-capture system would see it.
//!
//! On the wire (one UDP datagram per frame, JSON), in the shape of the Robotarium
//! tracker's `overhead_tracker/all_robot_pose_data`, keyed by robot id, plus the
//! robot's MAC and the emulator time:
//!
//! ```json
//! {"0": {"x": -1.35, "y": -0.75, "theta": 0.0, "powerData": 4.05, "charging": false,
//!        "mac": "02:47:52:00:00:00", "t": 12.345}, "1": {...}}
//! ```
//!
//! `x`, `y` in metres and `theta` in radians in the arena frame; `powerData` is the
//! battery's terminal voltage in volts; `t` is seconds since the emulator started.

use std::collections::BTreeMap;

use firmware::MacAddress;
use serde::{Deserialize, Serialize};

/// One robot in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    /// Robot index (the key on the wire).
    pub id: usize,
    /// The robot's MAC.
    pub mac: MacAddress,
    /// Metres.
    pub x_m: f64,
    /// Metres.
    pub y_m: f64,
    /// Radians.
    pub theta_rad: f64,
    /// Battery terminal voltage, volts (`powerData`).
    pub power_data_volts: f64,
    /// Whether the battery is charging.
    pub charging: bool,
}

/// All robots at one instant, sorted by id.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TruthFrame {
    /// Seconds since the emulator started.
    pub t_secs: f64,
    /// One sample per robot, by id.
    pub robots: Vec<TruthSample>,
}

/// A datagram that is not a ground-truth frame.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// Not JSON of the right shape.
    #[error("ground truth: {0}")]
    Json(#[from] serde_json::Error),
    /// A key is not a robot id.
    #[error("ground truth: key {0:?} is not a robot id")]
    Id(String),
    /// A MAC does not parse.
    #[error("ground truth: robot {0}: bad mac {1:?}")]
    Mac(usize, String),
}

#[derive(Serialize, Deserialize)]
struct WireSample {
    x: f64,
    y: f64,
    theta: f64,
    #[serde(rename = "powerData")]
    power_data: f64,
    charging: bool,
    mac: String,
    t: f64,
}

impl TruthFrame {
    /// The sample of robot `id`.
    pub fn get(&self, id: usize) -> Option<&TruthSample> {
        self.robots.iter().find(|s| s.id == id)
    }

    /// The wire form.
    pub fn to_json(&self) -> String {
        let map: BTreeMap<String, WireSample> = self
            .robots
            .iter()
            .map(|s| {
                let wire = WireSample {
                    x: s.x_m,
                    y: s.y_m,
                    theta: s.theta_rad,
                    power_data: s.power_data_volts,
                    charging: s.charging,
                    mac: s.mac.to_string(),
                    t: self.t_secs,
                };
                (s.id.to_string(), wire)
            })
            .collect();
        // Only finite numbers, strings and booleans: serialization cannot fail.
        serde_json::to_string(&map).unwrap_or_default()
    }

    /// Reads a frame from its wire form.
    pub fn parse(bytes: &[u8]) -> Result<TruthFrame, TruthError> {
        let map: BTreeMap<String, WireSample> = serde_json::from_slice(bytes)?;
        let mut frame = TruthFrame::default();
        for (key, w) in map {
            let id: usize = key.parse().map_err(|_| TruthError::Id(key.clone()))?;
            let mac = w
                .mac
                .parse()
                .map_err(|_| TruthError::Mac(id, w.mac.clone()))?;
            frame.t_secs = w.t;
            frame.robots.push(TruthSample {
                id,
                mac,
                x_m: w.x,
                y_m: w.y,
                theta_rad: w.theta,
                power_data_volts: w.power_data,
                charging: w.charging,
            });
        }
        frame.robots.sort_by_key(|s| s.id);
        Ok(frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_round_trip_in_the_tracker_shape() {
        let frame = TruthFrame {
            t_secs: 1.5,
            robots: (0..12)
                .map(|id| TruthSample {
                    id,
                    mac: crate::config::mac_for_index(id),
                    x_m: id as f64 * 0.1,
                    y_m: -0.2,
                    theta_rad: 0.3,
                    power_data_volts: 4.0,
                    charging: id % 2 == 0,
                })
                .collect(),
        };
        let json = frame.to_json();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let r3 = &v["3"];
        let mut keys: Vec<&str> = r3.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        keys.sort();
        assert_eq!(
            keys,
            ["charging", "mac", "powerData", "t", "theta", "x", "y"]
        );
        assert_eq!(r3["mac"], "02:47:52:00:00:03");
        assert_eq!(
            TruthFrame::parse(json.as_bytes()).unwrap(),
            frame,
            "sorted by id, not by key text"
        );
        assert!(TruthFrame::parse(br#"{"x": {}}"#).is_err());
    }
}
