//! [`TrackerConfig`]: dictionaries, reference markers, marker size and height, which robots
//! to expect. Checked once by [`crate::Tracker::new`]; the tracker keeps a frozen copy.

use std::fmt;
use std::str::FromStr;

use crate::error::{Result, TrackError};

/// One of OpenCV's predefined ArUco dictionaries `DICT_{n}X{n}_{len}` (n = 4..=7, len = 50,
/// 100, 250 or 1000). Within one n, a smaller dictionary is the first `len` markers of a
/// larger one (DICT_4X4_50 is ids 0..50 of DICT_4X4_100).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dictionary {
    side_bits: u8,
    len: u16,
}

impl Dictionary {
    /// The C++ tracker's robot dictionary (ids 0..50).
    pub const DICT_4X4_50: Dictionary = Dictionary {
        side_bits: 4,
        len: 50,
    };
    /// The Python tracker's dictionary (ids 0..100); it holds reference marker 50.
    pub const DICT_4X4_100: Dictionary = Dictionary {
        side_bits: 4,
        len: 100,
    };

    /// `DICT_{side_bits}X{side_bits}_{len}`; `None` if OpenCV has no such dictionary.
    #[must_use]
    pub fn new(side_bits: u8, len: u16) -> Option<Dictionary> {
        ((4..=7).contains(&side_bits) && [50, 100, 250, 1000].contains(&len))
            .then_some(Dictionary { side_bits, len })
    }

    /// Data bits along one side (4 for DICT_4X4_*).
    #[must_use]
    pub fn side_bits(&self) -> u8 {
        self.side_bits
    }

    /// Number of markers, ids `0..len`.
    #[must_use]
    pub fn len(&self) -> u16 {
        self.len
    }

    /// Always false; a dictionary has at least 50 markers.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether `id` is one of its markers.
    #[must_use]
    pub fn contains(&self, id: u32) -> bool {
        id < u32::from(self.len)
    }

    /// The larger of two dictionaries of the same family (which contains the other), or
    /// `None` for different marker sizes (then both are searched, one pass each).
    #[must_use]
    pub fn union(self, other: Dictionary) -> Option<Dictionary> {
        (self.side_bits == other.side_bits).then_some(if self.len >= other.len {
            self
        } else {
            other
        })
    }
}

impl fmt::Display for Dictionary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "DICT_{0}X{0}_{1}", self.side_bits, self.len)
    }
}

impl FromStr for Dictionary {
    type Err = String;

    /// `DICT_4X4_50`, `4x4_50` and `4X4_50` all parse.
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        let up = s.trim().to_ascii_uppercase();
        let body = up.strip_prefix("DICT_").unwrap_or(&up);
        let parsed = body.split_once('_').and_then(|(size, len)| {
            let (a, b) = size.split_once('X')?;
            let (a, b, len): (u8, u8, u16) = (a.parse().ok()?, b.parse().ok()?, len.parse().ok()?);
            (a == b).then_some(())?;
            Dictionary::new(a, len)
        });
        parsed.ok_or_else(|| {
            format!("unknown ArUco dictionary `{s}` (expected DICT_NXN_LEN, N in 4..=7, LEN in 50, 100, 250, 1000)")
        })
    }
}

/// A marker fixed on the floor whose arena position is known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceMarker {
    pub id: u32,
    /// Centre of the marker in the arena frame (metres, on the floor).
    pub position_m: [f64; 2],
}

/// The Robotarium's reference markers: ids 47, 48, 49, 50 at (-1, -1), (1, -1), (1, 1),
/// (-1, 1) m.
#[must_use]
pub fn robotarium_reference_markers() -> Vec<ReferenceMarker> {
    [
        (47, [-1.0, -1.0]),
        (48, [1.0, -1.0]),
        (49, [1.0, 1.0]),
        (50, [-1.0, 1.0]),
    ]
    .into_iter()
    .map(|(id, position_m)| ReferenceMarker { id, position_m })
    .collect()
}

/// GRITSBot marker side (ROBOTARIUM.md section 4), 6 cells including the black border.
pub const GRITSBOT_MARKER_SIDE_M: f64 = 0.036;

/// Height of a GRITSBot X's top, where its marker sits, assumed by the CLI's default and the
/// twin's tests: not a published figure (measure the robots and pass
/// `marker_height_m`); 6 cm is what twin-render's golden test draws.
pub const ASSUMED_GRITSBOT_TOP_M: f64 = 0.06;

/// What to track and how the arena is marked.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Dictionary of the robots' markers; a robot's id is its marker id.
    pub robot_dictionary: Dictionary,
    /// Dictionary of the reference markers.
    pub reference_dictionary: Dictionary,
    /// At least four, not all on one line; their ids are never robots.
    pub reference_markers: Vec<ReferenceMarker>,
    /// Side of a robot's marker (its black square), metres.
    pub marker_side_m: f64,
    /// Height of the robot markers above the floor, metres (the reference markers lie on
    /// it). The parallax this causes is corrected with the camera centre, see the crate docs.
    pub marker_height_m: f64,
    /// The robots expected in view: those not seen in a frame are reported missing. `None`:
    /// every robot id seen so far is expected.
    pub robot_ids: Option<Vec<u32>>,
    /// ArUco adaptive-threshold window, pixels (odd, >= 3): about half a marker's side
    /// in pixels suits small markers; one window means one thresholding pass.
    pub threshold_window_px: u32,
    /// ArUco adaptive-threshold constant (grey levels below the window's mean that count
    /// as dark): low enough that a blurred marker's black border is still dark.
    pub threshold_constant: f64,
    /// Gaussian smoothing (sigma, pixels) of the image the candidate outlines are searched
    /// in (sensor noise otherwise breaks them into specks); 0 searches the frame as it is.
    /// Markers are read and fitted on the frame itself.
    pub smoothing_px: f64,
    /// The rolling search's period, frames: once the arena is fitted, each frame follows
    /// the last frame's markers and searches one of this many bands of the frame's rows,
    /// in turn, so the whole frame is searched once every this many frames and a robot
    /// coming into view is found within that many (see [`crate::Tracker::track`]). The
    /// whole frame is searched at once only until the arena is fitted and when something
    /// the last frame saw is lost. 1 searches every frame in full.
    pub full_search_every: u32,
    /// Threads OpenCV may use, set when a [`crate::Tracker`] is made (OpenCV's
    /// `setNumThreads`, for the whole process); `None` leaves OpenCV's setting as it is.
    /// The default is 1: the tracker's calls into OpenCV are small and one after the
    /// other, and on the 2-core development machine OpenCV's second thread added about
    /// 1.3 ms of CPU time to a frame without making one shorter.
    pub opencv_threads: Option<u32>,
}

impl TrackerConfig {
    /// The Robotarium: robots in DICT_4X4_50, reference markers 47-50 in DICT_4X4_100,
    /// 36 mm markers at `marker_height_m` above the floor.
    #[must_use]
    pub fn robotarium(marker_height_m: f64) -> TrackerConfig {
        TrackerConfig {
            robot_dictionary: Dictionary::DICT_4X4_50,
            reference_dictionary: Dictionary::DICT_4X4_100,
            reference_markers: robotarium_reference_markers(),
            marker_side_m: GRITSBOT_MARKER_SIDE_M,
            marker_height_m,
            robot_ids: None,
            threshold_window_px: 7,
            threshold_constant: 5.0,
            smoothing_px: 0.7,
            full_search_every: 10,
            opencv_threads: Some(1),
        }
    }

    /// Sets the expected robots.
    #[must_use]
    pub fn with_robot_ids(self, ids: impl IntoIterator<Item = u32>) -> TrackerConfig {
        let mut ids: Vec<u32> = ids.into_iter().collect();
        ids.sort_unstable();
        ids.dedup();
        TrackerConfig {
            robot_ids: Some(ids),
            ..self
        }
    }

    /// Whether marker `id` is a robot (in the robot dictionary and not a reference marker).
    #[must_use]
    pub fn is_robot_id(&self, id: u32) -> bool {
        self.robot_dictionary.contains(id) && !self.reference_markers.iter().any(|r| r.id == id)
    }

    /// Checks every field; the first problem names its field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(TrackError::Config { field, reason });
        if self.opencv_threads == Some(0) {
            return bad("opencv_threads", "0 must be >= 1 (or unset)".into());
        }
        if !(self.marker_side_m.is_finite() && self.marker_side_m > 0.0) {
            return bad(
                "marker_side_m",
                format!("{} must be > 0", self.marker_side_m),
            );
        }
        if !(self.marker_height_m.is_finite() && self.marker_height_m >= 0.0) {
            return bad(
                "marker_height_m",
                format!("{} must be >= 0", self.marker_height_m),
            );
        }
        if self.threshold_window_px < 3 || self.threshold_window_px.is_multiple_of(2) {
            return bad(
                "threshold_window_px",
                format!("{} must be odd and >= 3", self.threshold_window_px),
            );
        }
        if !(self.threshold_constant.is_finite() && self.threshold_constant >= 0.0) {
            return bad(
                "threshold_constant",
                format!("{} must be >= 0", self.threshold_constant),
            );
        }
        if !(self.smoothing_px.is_finite() && (0.0..=3.0).contains(&self.smoothing_px)) {
            return bad(
                "smoothing_px",
                format!("{} must be in 0..=3", self.smoothing_px),
            );
        }
        if self.full_search_every == 0 {
            return bad("full_search_every", "must be >= 1".into());
        }
        let refs = &self.reference_markers;
        if refs.len() < 4 {
            return bad(
                "reference_markers",
                format!("need at least 4, got {}", refs.len()),
            );
        }
        for (i, r) in refs.iter().enumerate() {
            if !self.reference_dictionary.contains(r.id) {
                return bad(
                    "reference_markers",
                    format!("id {} is not in {}", r.id, self.reference_dictionary),
                );
            }
            if refs[..i].iter().any(|q| q.id == r.id) {
                return bad("reference_markers", format!("id {} appears twice", r.id));
            }
            if !r.position_m.iter().all(|v| v.is_finite()) {
                return bad(
                    "reference_markers",
                    format!("id {} position is not finite", r.id),
                );
            }
        }
        if !spans_plane(refs.iter().map(|r| r.position_m)) {
            return bad(
                "reference_markers",
                "their positions lie on one line".into(),
            );
        }
        if let Some(ids) = &self.robot_ids
            && let Some(id) = ids.iter().find(|id| !self.is_robot_id(**id))
        {
            return bad(
                "robot_ids",
                format!(
                    "{id} is not a robot marker (outside {} or a reference marker)",
                    self.robot_dictionary
                ),
            );
        }
        Ok(())
    }
}

/// True when not all points lie on one line (some triangle has an area above 1 cm^2).
fn spans_plane(pts: impl Iterator<Item = [f64; 2]>) -> bool {
    let pts: Vec<[f64; 2]> = pts.collect();
    let area = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs()
    };
    let n = pts.len();
    (0..n).any(|i| (i + 1..n).any(|j| (j + 1..n).any(|k| area(pts[i], pts[j], pts[k]) > 1e-4)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dictionaries_parse_and_print() {
        for s in ["DICT_4X4_50", "4x4_50", "dict_4x4_50"] {
            assert_eq!(s.parse::<Dictionary>().unwrap(), Dictionary::DICT_4X4_50);
        }
        assert_eq!(Dictionary::DICT_4X4_100.to_string(), "DICT_4X4_100");
        assert!("DICT_4X5_50".parse::<Dictionary>().is_err());
        assert!("DICT_4X4_51".parse::<Dictionary>().is_err());
        assert_eq!(
            Dictionary::DICT_4X4_50.union(Dictionary::DICT_4X4_100),
            Some(Dictionary::DICT_4X4_100)
        );
        assert_eq!(
            Dictionary::DICT_4X4_50.union(Dictionary::new(5, 50).unwrap()),
            None
        );
    }

    #[test]
    fn the_default_is_valid_and_bad_fields_are_named() {
        let ok = TrackerConfig::robotarium(0.05);
        ok.validate().unwrap();
        assert!(ok.is_robot_id(46) && !ok.is_robot_id(47) && !ok.is_robot_id(50));
        let field = |c: TrackerConfig| match c.validate() {
            Err(TrackError::Config { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let mut c = ok.clone();
        c.marker_side_m = -1.0;
        assert_eq!(field(c), "marker_side_m");
        let mut c = ok.clone();
        c.reference_dictionary = Dictionary::DICT_4X4_50;
        assert_eq!(field(c), "reference_markers"); // 50 is not in DICT_4X4_50
        let mut c = ok.clone();
        c.reference_markers.pop();
        assert_eq!(field(c), "reference_markers");
        assert_eq!(field(ok.clone().with_robot_ids([3, 48])), "robot_ids");
        let mut c = ok.clone();
        c.threshold_window_px = 8;
        assert_eq!(field(c), "threshold_window_px");
        let mut c = ok;
        for (i, r) in c.reference_markers.iter_mut().enumerate() {
            r.position_m = [i as f64, 2.0 * i as f64];
        }
        assert_eq!(field(c), "reference_markers");
    }
}
