//! What can go wrong making a recording.

use std::path::PathBuf;

/// A recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RerunError {
    /// The rerun SDK refused a log call or a stream.
    #[error("rerun: {0}")]
    Stream(#[from] re_sdk::RecordingStreamError),
    /// The `.rrd` file could not be created.
    #[error("cannot write the recording {}: {message}", path.display())]
    Save { path: PathBuf, message: String },
    /// No viewer to stream to (spawn or connect failed).
    #[error("{0}")]
    Viewer(String),
    /// The thread that logs the recording could not start, or stopped.
    #[error("{0}")]
    Thread(String),
    /// The recording could not be flushed in time.
    #[error("the recording was not flushed: {0}")]
    Flush(String),
    /// Reading the log being replayed failed.
    #[error(transparent)]
    Read(#[from] twin_record::ReadError),
    /// Writing the MCAP log failed.
    #[error(transparent)]
    Write(#[from] twin_record::WriteError),
}
