//! `twin replay`: a rerun recording from a log, without simulating again.

use std::time::Duration;

use twin_record::LogReader;

use crate::error::RerunError;
use crate::logger::FrameLogger;
use crate::target::{Targets, open};

/// What a replay did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplayStats {
    /// Frames logged.
    pub frames: u64,
    /// Whether the log was whole (else it was cut short and replayed up to
    /// its last complete chunk, without an end).
    pub complete: bool,
}

/// Replays the log `reader` onto `targets`: the same recording the run
/// made live with the same targets.
///
/// # Errors
/// A frame does not read, or the recording cannot be written.
pub fn replay(reader: &LogReader, targets: &Targets) -> Result<ReplayStats, RerunError> {
    let rec = open(targets, reader.info())?;
    let mut logger = FrameLogger::new(rec, reader.info(), reader.scene_text())?;
    let mut frames = reader.frames();
    for frame in frames.by_ref() {
        logger.log_frame(&frame?)?;
    }
    if let Some(end) = frames.run_end() {
        logger.log_end(end, frames.check_events())?;
    }
    let frames = logger.finish(Duration::from_secs(60))?;
    Ok(ReplayStats {
        frames,
        complete: reader.is_complete(),
    })
}
