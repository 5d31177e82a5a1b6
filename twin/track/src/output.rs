//! What the tracker reports per frame ([`TrackedFrame`]) and its JSON shapes: the testbed
//! tracker's `{id: {x, y, theta}}` and a fuller one for logs.

use serde_json::{Map, Value, json};

/// One robot's pose in the arena frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedPose {
    /// The robot's id (= its marker id).
    pub id: u32,
    pub x_m: f64,
    pub y_m: f64,
    /// Heading: the direction from the marker's left edge to its right edge as printed
    /// (the testbed's convention), counter-clockwise from +x, in `(-pi, pi]`.
    pub theta_rad: f64,
    /// The frame's capture time.
    pub t_s: f64,
    pub quality: PoseQuality,
    /// The marker's corners in the image (pixels, OpenCV order: the marker image's
    /// top-left, top-right, bottom-right, bottom-left as printed = back-left, front-left,
    /// front-right, back-right of the robot), refined when `quality.refined`.
    pub corners_px: [[f64; 2]; 4],
}

/// How much to trust a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseQuality {
    /// Mean side of the marker in the image, pixels: accuracy scales with it (about
    /// 12 px for a 36 mm marker under the testbed's camera).
    pub side_px: f64,
    /// RMS distance of the marker's four corners (in the arena frame) from a square of
    /// the configured side at the reported pose, metres: large for a wrong side, a
    /// wrong height, motion blur or a partly hidden marker.
    pub residual_m: f64,
    /// Whether the sub-pixel edge fit succeeded (else ArUco's corners were used).
    pub refined: bool,
}

/// Where the image-to-arena map of this frame came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArenaStatus {
    /// Fitted to the reference markers seen in this frame.
    Fitted {
        references: usize,
        /// RMS of the reference markers' fitted minus configured positions, metres
        /// (0 with exactly four).
        residual_m: f64,
    },
    /// Too few reference markers this frame: the last fit is used (the camera is fixed).
    Held { frames_since_fit: u64 },
    /// No fit yet: no poses can be given, every robot is missing.
    Unknown,
}

/// Time per stage of [`crate::Tracker::track`], seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// Colour to grey.
    pub convert_s: f64,
    /// OpenCV ArUco detection.
    pub detect_s: f64,
    /// Sub-pixel edge fit.
    pub refine_s: f64,
    /// Lens model removed from the corners.
    pub undistort_s: f64,
    /// Homography from the reference markers, camera centre.
    pub arena_s: f64,
    /// Corners to arena frame, height correction, poses.
    pub poses_s: f64,
}

impl StageTimes {
    #[must_use]
    pub fn total_s(&self) -> f64 {
        self.convert_s
            + self.detect_s
            + self.refine_s
            + self.undistort_s
            + self.arena_s
            + self.poses_s
    }
}

/// One frame's result.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackedFrame {
    pub index: u64,
    pub t_s: f64,
    pub arena: ArenaStatus,
    /// The camera's optical centre in the arena frame implied by the fit, metres.
    pub camera_centre_m: Option<[f64; 3]>,
    /// Robots seen, sorted by id.
    pub poses: Vec<TrackedPose>,
    /// Expected robots without a pose this frame, sorted (not seen, seen twice, or no
    /// arena frame yet). Never guessed from earlier frames.
    pub missing: Vec<u32>,
    /// Ids seen on more than one marker this frame (reported missing), sorted.
    pub duplicate_ids: Vec<u32>,
    /// Reference marker ids seen this frame, sorted.
    pub references_seen: Vec<u32>,
    /// Whether the whole frame was searched (else the last frame's markers were followed,
    /// windows around those lost searched and one band of rows, see
    /// [`crate::Tracker::track`]).
    pub full_search: bool,
    /// The rows `[from, to)` of the band searched this frame, when not in full.
    pub band_rows_px: Option<[u32; 2]>,
    pub stage_time_s: StageTimes,
}

impl TrackedFrame {
    /// The pose of robot `id`, if seen.
    #[must_use]
    pub fn pose(&self, id: u32) -> Option<&TrackedPose> {
        self.poses
            .binary_search_by_key(&id, |p| p.id)
            .ok()
            .map(|i| &self.poses[i])
    }

    /// The testbed tracker's shape: `{"<id>": {"x": .., "y": .., "theta": ..}, ...}` for
    /// the robots seen (metres, radians).
    #[must_use]
    pub fn to_tracker_json(&self) -> Value {
        let mut m = Map::new();
        for p in &self.poses {
            m.insert(
                p.id.to_string(),
                json!({ "x": p.x_m, "y": p.y_m, "theta": p.theta_rad }),
            );
        }
        Value::Object(m)
    }

    /// Everything, for logs: `{"frame", "t_s", "poses": {id: {x, y, theta, side_px,
    /// residual_m, refined}}, "missing": [..], "arena": "fitted"|"held"|"unknown"}`.
    #[must_use]
    pub fn to_log_json(&self) -> Value {
        let mut poses = Map::new();
        for p in &self.poses {
            poses.insert(
                p.id.to_string(),
                json!({
                    "x": p.x_m, "y": p.y_m, "theta": p.theta_rad,
                    "side_px": p.quality.side_px,
                    "residual_m": p.quality.residual_m,
                    "refined": p.quality.refined,
                }),
            );
        }
        let arena = match self.arena {
            ArenaStatus::Fitted { .. } => "fitted",
            ArenaStatus::Held { .. } => "held",
            ArenaStatus::Unknown => "unknown",
        };
        json!({
            "frame": self.index,
            "t_s": self.t_s,
            "poses": poses,
            "missing": self.missing,
            "arena": arena,
        })
    }
}
