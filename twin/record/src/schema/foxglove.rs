//! The Foxglove schemas the log uses (`foxglove.*`, JSON encoding), so that
//! Foxglove shows the arena, the robots' poses and the check events as they
//! are. Field names and meanings follow <https://docs.foxglove.dev/docs/visualization/message-schemas>.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

/// The frame every pose is in: the arena (x right, y up, origin at its
/// centre, metres).
pub const FRAME_ID: &str = "arena";

/// `foxglove` time: seconds and nanoseconds (here: simulated time since the
/// start of the run).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the start.
    #[must_use]
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the start.
    #[must_use]
    pub fn as_ns(self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }
}

/// `foxglove.Vector3` (m).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `foxglove.Pose`: a position and an orientation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    /// The pose of a robot at `[x_m, y_m, theta_rad]` in the plane: a
    /// rotation of `theta` about z.
    #[must_use]
    pub fn planar(p: [f64; 3]) -> Self {
        let (s, c) = (0.5 * p[2]).sin_cos();
        Self {
            position: Vector3 {
                x: p[0],
                y: p[1],
                z: 0.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: s,
                w: c,
            },
        }
    }

    /// Back to `[x_m, y_m, theta_rad]`: the heading is
    /// `2 atan2(q_z, q_w)` wrapped to `(-pi, pi]` (exact to an ulp or so).
    #[must_use]
    pub fn to_planar(&self) -> [f64; 3] {
        let q = self.orientation;
        let theta = twin_control::wrap_angle(2.0 * q.z.atan2(q.w));
        [self.position.x, self.position.y, theta]
    }
}

/// `foxglove.PosesInFrame`: every robot's pose, in scene order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosesInFrame<'a> {
    pub timestamp: Time,
    pub frame_id: Cow<'a, str>,
    pub poses: Cow<'a, [Pose]>,
}

impl PosesInFrame<'_> {
    /// The poses as `[x_m, y_m, theta_rad]`.
    #[must_use]
    pub fn planar(&self) -> Vec<[f64; 3]> {
        self.poses.iter().map(Pose::to_planar).collect()
    }
}

/// `foxglove.LogLevel`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
pub enum LogLevel {
    Debug,
    Info,
    Warning,
    Error,
    Fatal,
}

impl From<LogLevel> for u8 {
    fn from(l: LogLevel) -> u8 {
        match l {
            LogLevel::Debug => 1,
            LogLevel::Info => 2,
            LogLevel::Warning => 3,
            LogLevel::Error => 4,
            LogLevel::Fatal => 5,
        }
    }
}

impl TryFrom<u8> for LogLevel {
    type Error = String;
    fn try_from(v: u8) -> Result<Self, String> {
        Ok(match v {
            1 => LogLevel::Debug,
            2 => LogLevel::Info,
            3 => LogLevel::Warning,
            4 => LogLevel::Error,
            5 => LogLevel::Fatal,
            _ => return Err(format!("log level {v} is not 1-5")),
        })
    }
}

/// `foxglove.Log`: one end-of-run check event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Log {
    pub timestamp: Time,
    pub level: LogLevel,
    pub message: String,
    /// Who logged it (`twin.checks`).
    pub name: String,
    /// The scene file.
    pub file: String,
    pub line: u32,
}
