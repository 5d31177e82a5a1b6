//! [`VideoSource`]: video files and live cameras through OpenCV's `VideoCapture`.

use std::path::Path;
use std::time::Instant;

use opencv::core::Mat;
use opencv::prelude::*;
use opencv::videoio::{self, VideoCapture};

use crate::error::{Result, TrackError};
use crate::source::{Frame, FrameSource};

/// A video file or a camera device.
///
/// Time stamps: for a file, `index / fps` when the file states a frame rate, else the
/// container's position (`CAP_PROP_POS_MSEC`); for a device, seconds since it was opened,
/// read when the frame arrives.
pub struct VideoSource {
    capture: VideoCapture,
    name: String,
    next_index: u64,
    fps: f64,
    /// `Some(opened)` for a live device.
    live_since: Option<Instant>,
}

impl VideoSource {
    /// Opens a video file (any container and codec OpenCV's FFmpeg backend reads) or an
    /// image sequence named by a printf pattern (`frames/%04d.png`).
    pub fn open_file(path: &Path) -> Result<VideoSource> {
        let name = path.display().to_string();
        let bad = |reason: String| TrackError::Source {
            source_name: name.clone(),
            reason,
        };
        let pattern = path
            .file_name()
            .is_some_and(|f| f.to_string_lossy().contains('%'));
        let dir_exists = path
            .parent()
            .is_none_or(|d| d.as_os_str().is_empty() || d.is_dir());
        if pattern && !dir_exists {
            return Err(bad("no such folder".into()));
        }
        if !pattern && !path.is_file() {
            return Err(bad("no such file".into()));
        }
        let path_str = path
            .to_str()
            .ok_or_else(|| bad("the path is not UTF-8".into()))?;
        let capture = VideoCapture::from_file(path_str, videoio::CAP_ANY)?;
        if !capture.is_opened()? {
            return Err(bad(if pattern {
                "OpenCV finds no images matching the pattern".into()
            } else {
                "OpenCV cannot read it as a video".into()
            }));
        }
        let fps = capture.get(videoio::CAP_PROP_FPS)?;
        Ok(VideoSource {
            capture,
            name,
            next_index: 0,
            fps: if fps.is_finite() && fps > 0.0 {
                fps
            } else {
                0.0
            },
            live_since: None,
        })
    }

    /// Opens camera `index` (`/dev/video<index>` on Linux) and asks it for 1280 x 720.
    pub fn open_device(index: i32) -> Result<VideoSource> {
        let name = format!("device:{index}");
        let mut capture = VideoCapture::new(index, videoio::CAP_ANY)?;
        if !capture.is_opened()? {
            return Err(TrackError::Source {
                source_name: name,
                reason: "no camera with that index could be opened".into(),
            });
        }
        // Requests; a camera that cannot do them keeps its own mode.
        capture.set(videoio::CAP_PROP_FRAME_WIDTH, 1280.0)?;
        capture.set(videoio::CAP_PROP_FRAME_HEIGHT, 720.0)?;
        Ok(VideoSource {
            capture,
            name,
            next_index: 0,
            fps: 0.0,
            live_since: Some(Instant::now()),
        })
    }

    /// Frames per second the file states (0 when unknown or live).
    #[must_use]
    pub fn fps(&self) -> f64 {
        self.fps
    }
}

impl FrameSource for VideoSource {
    fn next_frame(&mut self) -> Result<Option<Frame>> {
        let mut image = Mat::default();
        if !self.capture.read(&mut image)? || image.empty() {
            if self.live_since.is_some() {
                return Err(TrackError::Source {
                    source_name: self.name.clone(),
                    reason: format!("the camera stopped after {} frames", self.next_index),
                });
            }
            return Ok(None);
        }
        let index = self.next_index;
        self.next_index += 1;
        let t_s = match self.live_since {
            Some(opened) => opened.elapsed().as_secs_f64(),
            None if self.fps > 0.0 => index as f64 / self.fps,
            None => self.capture.get(videoio::CAP_PROP_POS_MSEC)? / 1e3,
        };
        Ok(Some(Frame { index, t_s, image }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}
