//! [`TrackError`]: everything that can go wrong in this crate, each naming what to fix.

/// A tracking error. Per-frame outcomes (a robot not seen, no arena frame yet) are not
/// errors: they are reported in [`crate::TrackedFrame`].
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// A calibration file could not be read or a field is missing or wrong.
    #[error("calibration {origin}: field `{field}`: {reason}")]
    Calibration {
        /// The file (or `<memory>`).
        origin: String,
        field: &'static str,
        reason: String,
    },
    /// A tracker setting is out of range or inconsistent.
    #[error("tracker config: field `{field}`: {reason}")]
    Config { field: &'static str, reason: String },
    /// A frame source could not be opened or read.
    #[error("frame source {source_name}: {reason}")]
    Source { source_name: String, reason: String },
    /// A frame is not an 8-bit grey, BGR or BGRA image of the calibrated size.
    #[error("frame {index}: {reason}")]
    Frame { index: u64, reason: String },
    /// The pose log could not be written.
    #[error("pose log {path}: {reason}")]
    Log { path: String, reason: String },
    /// An OpenCV call failed (a bug or a broken installation, not bad input).
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    /// The renderer behind a rendered frame source failed.
    #[cfg(feature = "render")]
    #[error("renderer: {0}")]
    Render(#[from] twin_render::RenderError),
}

/// `Result` with [`TrackError`].
pub type Result<T> = std::result::Result<T, TrackError>;
