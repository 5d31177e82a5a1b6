//! MCAP logs of twin runs: the writer, the documented schemas, and the
//! public reader that replay, calibration and rendering read them with.
//!
//! A log holds, for one run: the scene file byte for byte (attachment
//! `scene.toml`), a `twin.run` metadata record, `/twin/run` (what was run)
//! and `/twin/arena` (the static world, for Foxglove) at the start; per
//! step `k`, one message on each per-step channel, at log time `t_k`
//! (simulated) with sequence `k`; at the end, the check events and the
//! run's summary. Per-step messages are protobuf (fast to write, exact
//! doubles), the others JSON with JSON Schema; poses, the static scene and
//! the check events use Foxglove's schemas so the log opens meaningfully in
//! Foxglove. Every channel, schema and unit is documented in
//! `docs/recording.md`.
//!
//! ```no_run
//! use twin_record::LogReader;
//!
//! let log = LogReader::open("recordings/demo/run.mcap")?;
//! let info = log.info();
//! println!("{}: {} robots, dt {} s", info.scene.name, info.robots.len(), info.dt_s);
//! for frame in log.frames() {
//!     let frame = frame?;
//!     // calibration: observed poses and the commands the motors executed
//!     let _ = (&frame.observed_poses, &frame.commands.applied, frame.time_s);
//! }
//! # Ok::<(), twin_record::ReadError>(())
//! ```
//!
//! # Layout
//! - [`channels`]: the channel table (topics, schema names, cadence).
//! - [`schema`]: one Rust type per schema (`foxglove.*`, `twin.*`).
//! - [`frame`]: one step as messages ([`StepMessages`]) and as a typed
//!   [`Frame`]; the live and the reading paths meet there.
//! - `writer`: [`LogWriter`], chunked and flushed at step boundaries.
//! - `encoded`: [`EncodedStep`], a step's messages encoded in one buffer.
//! - `background`: [`BackgroundWriter`], the writer on its own thread.
//! - [`handoff`]: [`handoff::Batches`], jobs handed to a thread a batch at a time.
//! - `reader`: [`LogReader`], tolerant of logs cut short.
//! - `frames`: [`Frames`], a log's steps in order.
//! - `proto`: the protobuf schemas (`proto/*.proto`, compiled by `build.rs`
//!   into the logs' `FileDescriptorSet`s and prost types) and the codecs.
//! - `arena`: the static `foxglove.SceneUpdate`.
//! - `error`: [`WriteError`], [`ReadError`].

mod arena;
mod background;
pub mod channels;
mod encoded;
mod error;
pub mod frame;
mod frames;
pub mod handoff;
#[doc(hidden)]
pub mod proto;
mod reader;
pub mod schema;
mod writer;

pub use background::BackgroundWriter;
pub use encoded::EncodedStep;
pub use error::{ReadError, WriteError};
pub use frame::{Frame, StepMessages};
pub use frames::Frames;
pub use proto::WireError;
pub use reader::{LogReader, LoggedFigure};
pub use writer::{Compression, LogOptions, LogWriter, check_events};
