//! [`Frame`] and [`FrameSource`], and [`SourceSpec`]: what `twin track <source>` names.

use std::path::PathBuf;
use std::str::FromStr;

use opencv::core::{self, Mat};
use opencv::imgproc;
use opencv::prelude::*;

use crate::error::{Result, TrackError};
use crate::source::VideoSource;

/// One camera image and when it was taken.
#[derive(Debug)]
pub struct Frame {
    /// Position in its stream, from 0.
    pub index: u64,
    /// Capture time, seconds from the start of the stream (see each source).
    pub t_s: f64,
    /// 8-bit grey (`CV_8UC1`), BGR (`CV_8UC3`) or BGRA (`CV_8UC4`), OpenCV's channel order.
    pub image: Mat,
}

impl Frame {
    /// From tightly packed sRGB RGBA8 rows, top row first (the renderer's frames).
    pub fn from_rgba(
        index: u64,
        t_s: f64,
        width_px: u32,
        height_px: u32,
        rgba: &[u8],
    ) -> Result<Frame> {
        let bad = |reason: String| TrackError::Frame { index, reason };
        let (w, h) = (width_px as usize, height_px as usize);
        if w == 0 || h == 0 || rgba.len() != w * h * 4 {
            return Err(bad(format!(
                "{} bytes is not {width_px} x {height_px} RGBA",
                rgba.len()
            )));
        }
        let flat = Mat::from_slice(rgba)?;
        let shaped = flat.reshape(4, height_px as i32)?;
        let mut image = Mat::default();
        imgproc::cvt_color_def(&shaped, &mut image, imgproc::COLOR_RGBA2BGR)?;
        Ok(Frame { index, t_s, image })
    }

    /// `[width, height]` in pixels.
    #[must_use]
    pub fn size_px(&self) -> [u32; 2] {
        [
            self.image.cols().max(0) as u32,
            self.image.rows().max(0) as u32,
        ]
    }

    /// The frame as 8-bit grey (a copy, continuous).
    pub fn to_gray(&self) -> Result<Mat> {
        let bad = |reason: String| TrackError::Frame {
            index: self.index,
            reason,
        };
        if self.image.empty() {
            return Err(bad("the image is empty".into()));
        }
        if self.image.depth() != core::CV_8U {
            return Err(bad(format!(
                "expected 8 bits a channel, got OpenCV depth {}",
                self.image.depth()
            )));
        }
        let code = match self.image.channels() {
            1 => return Ok(self.image.try_clone()?),
            3 => imgproc::COLOR_BGR2GRAY,
            4 => imgproc::COLOR_BGRA2GRAY,
            n => return Err(bad(format!("expected 1, 3 or 4 channels, got {n}"))),
        };
        let mut gray = Mat::default();
        imgproc::cvt_color_def(&self.image, &mut gray, code)?;
        Ok(gray)
    }
}

/// A stream of frames.
pub trait FrameSource {
    /// The next frame; `None` at the end of the stream.
    fn next_frame(&mut self) -> Result<Option<Frame>>;

    /// What it reads, for messages (a path, `device:0`, `rendered`).
    fn name(&self) -> &str;
}

/// A source named on the command line: `device:N` (or `/dev/videoN`) for a live camera,
/// anything else a video file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceSpec {
    File(PathBuf),
    Device(i32),
}

impl FromStr for SourceSpec {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        let device = s
            .strip_prefix("device:")
            .or_else(|| s.strip_prefix("/dev/video"));
        match device {
            Some(n) => n
                .parse::<i32>()
                .ok()
                .filter(|n| *n >= 0)
                .map(SourceSpec::Device)
                .ok_or_else(|| format!("`{s}`: expected device:N with N a camera index >= 0")),
            None if s.is_empty() => Err("empty source".into()),
            None => Ok(SourceSpec::File(PathBuf::from(s))),
        }
    }
}

/// Opens a video file or camera.
pub fn open_source(spec: &SourceSpec) -> Result<Box<dyn FrameSource>> {
    Ok(match spec {
        SourceSpec::File(path) => Box::new(VideoSource::open_file(path)?),
        SourceSpec::Device(index) => Box::new(VideoSource::open_device(*index)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!("device:2".parse(), Ok(SourceSpec::Device(2)));
        assert_eq!("/dev/video0".parse(), Ok(SourceSpec::Device(0)));
        assert_eq!(
            "run.mp4".parse(),
            Ok(SourceSpec::File(PathBuf::from("run.mp4")))
        );
        assert!("device:x".parse::<SourceSpec>().is_err());
        assert!("device:-1".parse::<SourceSpec>().is_err());
        assert!("".parse::<SourceSpec>().is_err());
    }
}
