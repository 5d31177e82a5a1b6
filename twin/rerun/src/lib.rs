//! rerun recordings of twin runs: live, from the step records of a run,
//! and replayed from its MCAP log without simulating again. Both go through
//! the same [`FrameLogger`], fed the same [`twin_record::Frame`]s, so a
//! replay equals the recording made during the run.
//!
//! A recording shows, on the timelines `step` (sequence) and `sim_time`
//! (simulated time): the arena, walls, obstacles and chargers; the robots
//! with heading, id and colour; their trajectories; nominal and safe
//! velocity arrows; safety-distance circles; contact points and impulses;
//! per-robot damage, safety scores and barrier deviation as time series;
//! the check events. The entity paths are in [`paths`] and
//! `docs/recording.md`.
//!
//! # Layout
//! - [`paths`]: the entity paths and timelines.
//! - [`style`]: colours and scales.
//! - `statics`: what is logged once (arena, scene, styles).
//! - `logger`: [`FrameLogger`], frame by frame.
//! - `target`: [`Targets`] (`.rrd`, spawn, connect) and the stream.
//! - `recorder`: [`RunRecorder`], the MCAP log and the rerun recording of a
//!   live run.
//! - `replay`: [`replay`], a log to a recording.
//! - `operation`: [`save_operation`], a continuous operation's batteries.
//! - `error`: [`RerunError`].

mod error;
mod logger;
mod operation;
pub mod paths;
mod recorder;
mod replay;
mod statics;
pub mod style;
mod target;

pub use error::RerunError;
pub use logger::FrameLogger;
pub use operation::{OPERATION_TIMELINE, save_operation};
pub use recorder::RunRecorder;
pub use replay::{ReplayStats, replay};
pub use statics::safety_radius_m;
pub use target::{APPLICATION_ID, DEFAULT_VIEWER, Targets, open, recording_id};
