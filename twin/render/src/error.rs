//! The crate's error type: one enum, each variant something a user can act on.

use std::path::PathBuf;

/// Everything that can go wrong while setting up, rendering or writing frames.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No wgpu adapter on any of the requested backends (no GPU driver and no software
    /// rasterizer such as Mesa lavapipe / llvmpipe).
    #[error(
        "no graphics adapter found for backends {backends}: install a GPU driver or Mesa's \
         software rasterizer (Debian: `apt-get install mesa-vulkan-drivers`), or pick other \
         backends with WGPU_BACKEND=vulkan|gl ({details})"
    )]
    NoAdapter {
        /// The backends that were searched, e.g. "VULKAN | GL".
        backends: String,
        /// What wgpu said.
        details: String,
    },
    /// The adapter exists but refused to create a device.
    #[error("the adapter {adapter} could not create a device: {details}")]
    RequestDevice { adapter: String, details: String },
    /// A render option is out of range.
    #[error("invalid render option `{field}`: {reason}")]
    InvalidOption { field: &'static str, reason: String },
    /// Scene or frame data that cannot be drawn (non-finite robots are skipped and counted
    /// instead, see [`crate::FrameImage::skipped_items`]).
    #[error("invalid scene data `{field}`: {reason}")]
    InvalidScene { field: String, reason: String },
    /// The marker id has no pattern in DICT_4X4_100.
    #[error("marker id {id} is not in DICT_4X4_100 (ids 0..100; DICT_4X4_50 is ids 0..50)")]
    UnknownMarker { id: u32 },
    /// The GPU reported an error (validation, out of memory, device lost, map failure).
    #[error("GPU error during {stage}: {details}")]
    Gpu {
        stage: &'static str,
        details: String,
    },
    /// `ffmpeg` could not be started.
    #[error(
        "could not start `{program}`: {source}; install ffmpeg (Debian: `apt-get install ffmpeg`) \
         or use PNG frame output"
    )]
    FfmpegMissing {
        program: String,
        #[source]
        source: std::io::Error,
    },
    /// `ffmpeg` exited with an error or stopped reading frames.
    #[error("ffmpeg failed writing {path}: {details}")]
    Encode { path: PathBuf, details: String },
    /// A frame handed to a sink had the wrong size.
    #[error("frame is {got} bytes, expected {expected} ({width_px}x{height_px} RGBA8)")]
    FrameSize {
        got: usize,
        expected: usize,
        width_px: u32,
        height_px: u32,
    },
    /// Reading or writing a file failed.
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Encoding or decoding a PNG failed.
    #[error("PNG {path}: {details}")]
    Png { path: PathBuf, details: String },
}

/// Shorthand for this crate's results.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;
