//! H.264 MP4 output: frames piped into an `ffmpeg` subprocess (libx264) from a writer
//! thread.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;

use crate::error::{RenderError, Result};
use crate::frames::{FrameSink, PixelFormat, Worker};

/// Settings for [`VideoEncoder`].
#[derive(Debug, Clone, PartialEq)]
pub struct VideoSettings {
    pub width_px: u32,
    pub height_px: u32,
    pub fps: f64,
    /// `ffmpeg` program (default "ffmpeg" on PATH).
    pub ffmpeg: PathBuf,
    /// x264 preset; "veryfast" keeps encoding ahead of rendering.
    pub preset: String,
    /// x264 constant rate factor (0-51, lower is better; 23 is x264's default).
    pub crf: u8,
    /// What frames arrive as: NV12 (the renderer converts on the GPU; the default) or RGBA
    /// (ffmpeg converts).
    pub input: PixelFormat,
}

impl VideoSettings {
    /// H.264 (libx264, yuv420p) in MP4 at `fps`.
    #[must_use]
    pub fn h264(width_px: u32, height_px: u32, fps: f64) -> VideoSettings {
        VideoSettings {
            width_px,
            height_px,
            fps,
            ffmpeg: PathBuf::from("ffmpeg"),
            preset: "veryfast".into(),
            crf: 23,
            input: PixelFormat::Nv12,
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |field, reason: String| Err(RenderError::InvalidOption { field, reason });
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= 1000.0) {
            return bad("fps", format!("{} must be in (0, 1000]", self.fps));
        }
        if self.width_px % 2 == 1
            || self.height_px % 2 == 1
            || self.width_px == 0
            || self.height_px == 0
        {
            return bad(
                "width_px/height_px",
                format!(
                    "{}x{}: H.264 with yuv420p needs even, non-zero sides",
                    self.width_px, self.height_px
                ),
            );
        }
        if self.crf > 51 {
            return bad("crf", format!("{} is outside 0..=51", self.crf));
        }
        if self.preset.is_empty() || !self.preset.bytes().all(|b| b.is_ascii_lowercase()) {
            return bad(
                "preset",
                format!("{:?} is not an x264 preset name", self.preset),
            );
        }
        Ok(())
    }
}

/// What [`VideoEncoder::finish`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoSummary {
    pub path: PathBuf,
    pub frames: u64,
    pub duration_s: f64,
}

/// Pipes raw frames into `ffmpeg -f rawvideo -pix_fmt nv12 ... -c:v libx264 out.mp4` (H.264,
/// 4:2:0), tagged BT.709 limited range (the colour the NV12 conversion makes).
pub struct VideoEncoder {
    settings: VideoSettings,
    path: PathBuf,
    /// `None` once finished.
    child: Option<Child>,
    worker: Worker,
    stderr: Option<JoinHandle<String>>,
    frame_bytes: usize,
}

impl VideoEncoder {
    /// Starts ffmpeg writing `path` (overwritten).
    pub fn create(path: &Path, settings: VideoSettings) -> Result<VideoEncoder> {
        settings.validate()?;
        let size = format!("{}x{}", settings.width_px, settings.height_px);
        let fps = format!("{}", settings.fps);
        let crf = settings.crf.to_string();
        let mut cmd = Command::new(&settings.ffmpeg);
        cmd.args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", settings.input.ffmpeg_name()])
            .args(["-s", &size, "-framerate", &fps, "-i", "pipe:0"]);
        if settings.input == PixelFormat::Rgba8 {
            // Convert with the matrix the tags below declare.
            cmd.args([
                "-vf",
                "scale=out_color_matrix=bt709:out_range=tv,format=yuv420p",
            ]);
        }
        // NV12 goes to x264 as it is (4:2:0; ffprobe reports the stream as yuv420p).
        let mut child = cmd
            .args(["-c:v", "libx264", "-preset", &settings.preset, "-crf", &crf])
            .args(["-colorspace", "bt709", "-color_primaries", "bt709"])
            .args(["-color_trc", "bt709", "-color_range", "tv"])
            .args(["-r", &fps, "-movflags", "+faststart", "-f", "mp4"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| RenderError::FfmpegMissing {
                program: settings.ffmpeg.display().to_string(),
                source,
            })?;
        let encode_err = |details: &str| RenderError::Encode {
            path: path.to_path_buf(),
            details: details.to_string(),
        };
        let mut stdin = child
            .stdin
            .take()
            .ok_or_else(|| encode_err("no stdin pipe"))?;
        let mut err_pipe = child
            .stderr
            .take()
            .ok_or_else(|| encode_err("no stderr pipe"))?;
        let stderr = std::thread::Builder::new()
            .name("ffmpeg stderr".into())
            .spawn(move || {
                let mut s = String::new();
                let _ = err_pipe.read_to_string(&mut s);
                s
            })
            .ok();
        let worker = Worker::spawn("ffmpeg writer", move |frame, _| {
            stdin.write_all(frame).map_err(|e| e.to_string())
        })?;
        Ok(VideoEncoder {
            frame_bytes: settings
                .input
                .frame_bytes(settings.width_px, settings.height_px),
            settings,
            path: path.to_path_buf(),
            child: Some(child),
            worker,
            stderr,
        })
    }

    /// Closes the pipe, waits for ffmpeg and reports what it wrote.
    pub fn finish(mut self) -> Result<VideoSummary> {
        let written = self.worker.finish();
        let status = match self.child.take() {
            Some(mut c) => c.wait(),
            None => Err(std::io::Error::other("already finished")),
        };
        let stderr = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        let fail = |details: String| RenderError::Encode {
            path: self.path.clone(),
            details: format!("{details}; ffmpeg said: {}", stderr.trim()),
        };
        let frames = written.map_err(|e| fail(format!("writing frames: {e}")))?;
        match status {
            Ok(s) if s.success() => Ok(VideoSummary {
                path: self.path.clone(),
                frames,
                duration_s: frames as f64 / self.settings.fps,
            }),
            Ok(s) => Err(fail(format!("exit status {s}"))),
            Err(e) => Err(fail(format!("waiting for ffmpeg: {e}"))),
        }
    }
}

impl Drop for VideoEncoder {
    /// Dropped without [`VideoEncoder::finish`]: the video is abandoned (ffmpeg is stopped).
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = self.worker.finish();
            let _ = child.wait();
        }
    }
}

impl FrameSink for VideoEncoder {
    fn pixel_format(&self) -> PixelFormat {
        self.settings.input
    }

    fn push_frame(&mut self, rgba: Vec<u8>) -> Result<()> {
        if rgba.len() != self.frame_bytes {
            return Err(RenderError::FrameSize {
                got: rgba.len(),
                expected: self.frame_bytes,
                width_px: self.settings.width_px,
                height_px: self.settings.height_px,
            });
        }
        self.worker.send(rgba).map_err(|()| RenderError::Encode {
            path: self.path.clone(),
            details: "ffmpeg stopped reading frames (call finish() for its message)".into(),
        })
    }

    fn spare_buffer(&mut self) -> Option<Vec<u8>> {
        self.worker.spares.try_recv().ok()
    }
}
