//! Frame sources: one interface ([`FrameSource`]) over video files, live cameras
//! (OpenCV's capture API) and frames rendered by the twin's camera view.

mod frame;
#[cfg(feature = "render")]
mod rendered;
mod video;

pub use frame::{Frame, FrameSource, SourceSpec, open_source};
#[cfg(feature = "render")]
pub use rendered::{RenderedCamera, RenderedSource, calibration_of, config_for_scene};
pub use video::VideoSource;
