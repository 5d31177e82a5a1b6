//! # twin-track: the overhead camera's robot tracker, on OpenCV
//!
//! Finds the robots' ArUco markers in camera frames (OpenCV 4.6's contrib `aruco`),
//! removes the lens distortion with a calibration in the format of the testbed tracker's
//! `camera_calib.yml`, maps the image to the arena with a homography fitted to the
//! reference markers on the floor, corrects for the height of the robots' markers, and
//! returns each robot's pose `(x, y, theta)` with the frame's time stamp and a quality
//! measure. Robots not seen are reported missing, never guessed.
//!
//! ```no_run
//! use twin_track::*;
//! let calib = CameraCalibration::load("camera_calib.yml".as_ref())?;
//! let mut tracker = Tracker::new(calib, TrackerConfig::robotarium(0.06))?;
//! let mut source = open_source(&"device:0".parse().unwrap())?;
//! while let Some(frame) = source.next_frame()? {
//!     let tracked = tracker.track(&frame)?;
//!     println!("{}", tracked.to_tracker_json()); // {"3": {"x": .., "y": .., "theta": ..}}
//! }
//! # Ok::<(), TrackError>(())
//! ```
//!
//! ## Layout
//! - [`calib`]: [`CameraCalibration`], FileStorage `camera_calib.yml` in and out; the
//!   published 1280 x 720 calibration in `data/camera_calib_1280x720.yml`.
//! - [`config`]: [`TrackerConfig`], [`Dictionary`], [`ReferenceMarker`].
//! - `detect`: candidate outlines, on the frame smoothed first when it is noisy
//!   ([`noise_level`]): for a full search OpenCV's candidate search without its reading
//!   of the bits (dark outlines, and bright ones, quiet zones, when it misses something);
//!   for a tracked frame OpenCV ArUco detection (ids, rough corners, rejected outlines) of
//!   a band of rows or a mosaic of windows and of their negatives (the rolling search, see
//!   [`Tracker`]); `threshold`: the full search's dark and bright binaries (OpenCV's
//!   adaptive threshold of the frame and of its negative) in one pass; `refine`:
//!   sub-pixel corners from the marker's edges; `candidates`: which outlines are read and
//!   how; `model`: the blurred marker `a + c W + e O` in cell coordinates; `decode`: the
//!   id of a rejected outline as the code (and rotation) whose blurred pattern explains its
//!   pixels; `align`: the outline and blur fitted to the pixels for a known code
//!   (Levenberg-Marquardt); [`geometry`]: homography, camera centre, height correction,
//!   pose of a square, in plain `f64`.
//! - `tracker`: [`Tracker`], the stages `convert -> detect -> refine -> undistort ->
//!   arena -> poses`, each timed; [`output`]: [`TrackedFrame`], [`TrackedPose`] and their
//!   JSON shapes.
//! - [`source`]: [`FrameSource`] over video files and cameras ([`VideoSource`]) and frames
//!   rendered by `twin-render`'s camera view ([`RenderedSource`], feature `render`).
//! - [`log`]: [`PoseLog`], poses to MCAP.
//! - `bridge` (feature `hwbridge`): the camera pipeline as an `hwbridge::PoseSource`
//!   (`camera_feed`, `CameraFeed`, `CameraPoseSource`) for mixed experiments.
//!
//! ## Conventions
//! - Arena frame: metres, x right along the 3.2 m side, y along the 2 m side, origin at the
//!   centre, z up from the floor; angles in radians, counter-clockwise from +x, in
//!   `(-pi, pi]`. Pixels are OpenCV's (`(0, 0)` is the centre of the top-left pixel).
//! - A robot's id is its marker's id. Its heading is the testbed's (its Python tracker's):
//!   the direction from the marker's left edge to its right edge as printed, `(c1 + c2 -
//!   c0 - c3) / 2` with OpenCV's corners c0..c3 (top-left, top-right, bottom-right,
//!   bottom-left) in the arena frame: the robot faces the printed right-hand edge, not the
//!   top. It is averaged over the four edges; the position is the marker's centre.
//! - Dictionaries: robots in DICT_4X4_50 by default (the C++ tracker's), reference markers
//!   in DICT_4X4_100 (the Python tracker's), since reference marker 50 is outside
//!   DICT_4X4_50. DICT_4X4_50 is the first 50 markers of DICT_4X4_100, so one detection
//!   pass with DICT_4X4_100 finds both; ids 47-49 are reference markers, never robots, and
//!   ids 50-99 are ignored unless the robot dictionary is DICT_4X4_100.
//! - Height correction: the homography maps the floor (z = 0), where the reference markers
//!   lie. A robot's marker is `marker_height_m` higher, so its image point maps to the
//!   floor point behind it on the camera ray; decomposing the homography (in normalized
//!   image coordinates, `H = s [r1 r2 t]`) gives the camera centre `C = -R^T t`, and the
//!   marker point is that ray cut at the marker height: `p = c + (p_floor - c)(1 - h / C_z)`.
//!   Uncorrected, a 6 cm robot near the arena's corner under a camera 3 m up is off by
//!   about 4 cm.
//! - Time: a pose carries its frame's `t_s` (see [`VideoSource`] for each source's clock).

mod align;
#[cfg(feature = "hwbridge")]
pub mod bridge;
pub mod calib;
mod candidates;
pub mod config;
mod decode;
mod detect;
mod error;
pub mod geometry;
pub mod log;
mod model;
pub mod output;
mod refine;
pub mod source;
mod threshold;
mod tracker;

#[cfg(feature = "hwbridge")]
pub use bridge::{CameraFeed, CameraPoseSource, camera_feed};
pub use calib::CameraCalibration;
pub use config::{Dictionary, ReferenceMarker, TrackerConfig, robotarium_reference_markers};
pub use detect::noise_level;
pub use error::{Result, TrackError};
pub use log::PoseLog;
pub use output::{ArenaStatus, PoseQuality, StageTimes, TrackedFrame, TrackedPose};
pub use source::{Frame, FrameSource, SourceSpec, VideoSource, open_source};
#[cfg(feature = "render")]
pub use source::{RenderedCamera, RenderedSource, calibration_of, config_for_scene};
pub use tracker::Tracker;
