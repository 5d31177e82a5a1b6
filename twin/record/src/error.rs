//! What can go wrong writing or reading a log.

use std::path::PathBuf;

/// Writing a log failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The file could not be created or written.
    #[error("cannot write the log {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The MCAP writer failed (usually an I/O error underneath).
    #[error("MCAP writer: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be encoded.
    #[error("cannot encode a message for {topic}: {source}")]
    Encode {
        topic: &'static str,
        source: serde_json::Error,
    },
    /// The writer thread could not start or stopped unexpectedly.
    #[error("log writer thread: {0}")]
    Thread(String),
    /// The writer was used after an earlier failure.
    #[error("the log writer failed earlier and is closed")]
    Closed,
}

/// Reading a log failed: the error names what is wrong and where.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Not an MCAP file at all.
    #[error("not an MCAP file: {0}")]
    NotMcap(mcap::McapError),
    /// A complete (not cut short) file with a record that does not parse.
    #[error("corrupt log: {0}")]
    Corrupt(mcap::McapError),
    /// A record or message the log must have is missing.
    #[error("not a twin log: no {0}")]
    Missing(&'static str),
    /// A log of another format (or a newer version of this one).
    #[error("unsupported log format {found:?} (this reader reads {expected:?})")]
    Format {
        found: String,
        expected: &'static str,
    },
    /// A message does not match its schema.
    #[error("bad message on {topic}{}: {what}", at_step(*step))]
    Message {
        topic: &'static str,
        step: Option<u64>,
        what: String,
    },
    /// A message parses but does not fit the run (wrong sizes, indices,
    /// steps out of order, a missing part of a step).
    #[error("inconsistent log{}: {what}", at_step(*step))]
    Inconsistent { step: Option<u64>, what: String },
    /// The scene attachment is not UTF-8 text.
    #[error("the scene attachment is not UTF-8 text")]
    SceneText,
}

fn at_step(step: Option<u64>) -> String {
    step.map_or_else(String::new, |k| format!(" at step {k}"))
}
