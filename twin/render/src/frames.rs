//! Frame buffers and where they go: the [`PixelFormat`]s, the [`FrameSink`] trait, frames
//! in memory ([`CollectFrames`]) and a folder of PNGs ([`PngSequence`]). Sinks that write
//! files work on their own thread (a `Worker`) so rendering goes on meanwhile.

use std::path::{Path, PathBuf};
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

    pub(crate) fn ffmpeg_name(self) -> &'static str {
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

/// Frames kept in memory (tests, small runs), in `format` (RGBA by default).
#[derive(Debug, Default)]
pub struct CollectFrames {
    pub format: PixelFormat,
    pub frames: Vec<Vec<u8>>,
}

impl FrameSink for CollectFrames {
    fn push_frame(&mut self, frame: Vec<u8>) -> Result<()> {
        self.frames.push(frame);
        Ok(())
    }

    fn pixel_format(&self) -> PixelFormat {
        self.format
    }
}

/// Frame buffers go to a worker thread and come back empty for reuse.
pub(crate) struct Worker {
    tx: Option<SyncSender<Vec<u8>>>,
    pub(crate) spares: Receiver<Vec<u8>>,
    handle: Option<JoinHandle<std::result::Result<u64, String>>>,
}

impl Worker {
    pub(crate) fn spawn(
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
    pub(crate) fn send(&mut self, frame: Vec<u8>) -> std::result::Result<(), ()> {
        self.tx.as_ref().ok_or(())?.send(frame).map_err(|_| ())
    }

    pub(crate) fn finish(&mut self) -> std::result::Result<u64, String> {
        self.tx = None;
        match self.handle.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err("worker thread panicked".into())),
            None => Err("already finished".into()),
        }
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
