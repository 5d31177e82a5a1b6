//! Where frames go: an H.264 MP4 through an `ffmpeg` subprocess, a folder of PNGs, or
//! memory. Each file-writing sink works on its own thread so rendering goes on meanwhile.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use crate::error::{RenderError, Result};

/// How a frame's pixels are laid out in its buffer (rows top first, tightly packed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PixelFormat {
    /// sRGB RGBA8, 4 bytes a pixel.
    #[default]
    Rgba8,
    /// NV12: a Y plane (w x h bytes) then interleaved Cb, Cr at half resolution
    /// (w x h / 2 bytes); BT.709 limited range from the sRGB-encoded colour. Even sides only.
    Nv12,
}

impl PixelFormat {
    /// Bytes of one `w x h` frame.
    #[must_use]
    pub fn frame_bytes(self, width_px: u32, height_px: u32) -> usize {
        let n = width_px as usize * height_px as usize;
        match self {
            PixelFormat::Rgba8 => 4 * n,
            PixelFormat::Nv12 => n + n / 2,
        }
    }

    fn ffmpeg_name(self) -> &'static str {
        match self {
            PixelFormat::Rgba8 => "rgba",
            PixelFormat::Nv12 => "nv12",
        }
    }
}

/// Receives rendered frames in order, in the sink's [`FrameSink::pixel_format`].
pub trait FrameSink {
    /// Takes one frame; may block while the sink is behind.
    fn push_frame(&mut self, frame: Vec<u8>) -> Result<()>;

    /// The layout this sink wants (the renderer converts on the GPU).
    fn pixel_format(&self) -> PixelFormat {
        PixelFormat::Rgba8
    }

    /// A used frame buffer to render the next frame into, if the sink has one spare.
    fn spare_buffer(&mut self) -> Option<Vec<u8>> {
        None
    }
}

/// Frames kept in memory (tests, small runs).
#[derive(Debug, Default)]
pub struct CollectFrames {
    pub frames: Vec<Vec<u8>>,
}

impl FrameSink for CollectFrames {
    fn push_frame(&mut self, rgba: Vec<u8>) -> Result<()> {
        self.frames.push(rgba);
        Ok(())
    }
}

/// Frame buffers go to a worker thread and come back empty for reuse.
struct Worker {
    tx: Option<SyncSender<Vec<u8>>>,
    spares: Receiver<Vec<u8>>,
    handle: Option<JoinHandle<std::result::Result<u64, String>>>,
}

impl Worker {
    fn spawn(
        name: &str,
        mut job: impl FnMut(&[u8], u64) -> std::result::Result<(), String> + Send + 'static,
    ) -> Result<Worker> {
        let (tx, rx) = sync_channel::<Vec<u8>>(3);
        let (spare_tx, spares) = sync_channel::<Vec<u8>>(4);
        let handle = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                let mut n = 0u64;
                for frame in rx {
                    job(&frame, n)?;
                    n += 1;
                    let _ = spare_tx.try_send(frame);
                }
                Ok(n)
            })
            .map_err(|source| RenderError::Io {
                action: "spawn thread",
                path: PathBuf::from(name),
                source,
            })?;
        Ok(Worker {
            tx: Some(tx),
            spares,
            handle: Some(handle),
        })
    }

    /// `Err(details)` if the worker stopped (then `finish` says why).
    fn send(&mut self, frame: Vec<u8>) -> std::result::Result<(), ()> {
        self.tx.as_ref().ok_or(())?.send(frame).map_err(|_| ())
    }

    fn finish(&mut self) -> std::result::Result<u64, String> {
        self.tx = None;
        match self.handle.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err("worker thread panicked".into())),
            None => Err("already finished".into()),
        }
    }
}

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
    child: Child,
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
            child,
            worker,
            stderr,
        })
    }

    /// Closes the pipe, waits for ffmpeg and reports what it wrote.
    pub fn finish(mut self) -> Result<VideoSummary> {
        let written = self.worker.finish();
        let status = self.child.wait();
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

/// Writes an RGBA8 image as PNG (fast compression).
pub fn write_png(path: &Path, rgba: &[u8], width_px: u32, height_px: u32) -> Result<()> {
    use image::ImageEncoder;
    let file = std::fs::File::create(path).map_err(|source| RenderError::Io {
        action: "create",
        path: path.to_path_buf(),
        source,
    })?;
    let enc = image::codecs::png::PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    );
    enc.write_image(rgba, width_px, height_px, image::ExtendedColorType::Rgba8)
        .map_err(|e| RenderError::Png {
            path: path.to_path_buf(),
            details: e.to_string(),
        })
}

/// Writes `frame_000000.png`, `frame_000001.png`, ... into a folder (created if missing).
pub struct PngSequence {
    dir: PathBuf,
    worker: Worker,
    frame_bytes: usize,
    width_px: u32,
    height_px: u32,
}

impl PngSequence {
    pub fn create(dir: &Path, width_px: u32, height_px: u32) -> Result<PngSequence> {
        std::fs::create_dir_all(dir).map_err(|source| RenderError::Io {
            action: "create folder",
            path: dir.to_path_buf(),
            source,
        })?;
        let d = dir.to_path_buf();
        let worker = Worker::spawn("png writer", move |frame, n| {
            write_png(
                &d.join(format!("frame_{n:06}.png")),
                frame,
                width_px,
                height_px,
            )
            .map_err(|e| e.to_string())
        })?;
        Ok(PngSequence {
            dir: dir.to_path_buf(),
            worker,
            frame_bytes: width_px as usize * height_px as usize * 4,
            width_px,
            height_px,
        })
    }

    /// Waits for the last file; returns how many were written.
    pub fn finish(mut self) -> Result<u64> {
        self.worker.finish().map_err(|details| RenderError::Png {
            path: self.dir.clone(),
            details,
        })
    }
}

impl FrameSink for PngSequence {
    fn push_frame(&mut self, rgba: Vec<u8>) -> Result<()> {
        if rgba.len() != self.frame_bytes {
            return Err(RenderError::FrameSize {
                got: rgba.len(),
                expected: self.frame_bytes,
                width_px: self.width_px,
                height_px: self.height_px,
            });
        }
        self.worker.send(rgba).map_err(|()| RenderError::Png {
            path: self.dir.clone(),
            details: "the PNG writer stopped (call finish() for its message)".into(),
        })
    }

    fn spare_buffer(&mut self) -> Option<Vec<u8>> {
        self.worker.spares.try_recv().ok()
    }
}
