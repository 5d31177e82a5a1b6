//! Readback: the frame's planes (the RGBA output, or NV12's Y and CbCr) are copied into one
//! of a few staging buffers (rows padded to 256 bytes), mapped once their submission is
//! done, unpadded into a frame buffer and unmapped.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use crate::error::{RenderError, Result};
use crate::frames::PixelFormat;
use crate::renderer::Renderer;

const MAP_IDLE: u8 = 0;
const MAP_PENDING: u8 = 1;
const MAP_DONE: u8 = 2;
const MAP_FAILED: u8 = 3;

/// A staging buffer and its map state.
pub(crate) struct Staging {
    pub buffer: wgpu::Buffer,
    pub state: Arc<AtomicU8>,
    pub submission: Option<wgpu::SubmissionIndex>,
    pub format: PixelFormat,
}

/// Where one plane lies in a staging buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Plane {
    offset: u64,
    row_bytes: u32,
    padded_row_bytes: u32,
    rows: u32,
}

fn padded(row_bytes: u32) -> u32 {
    row_bytes.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// The planes of `format` for a `w x h` frame (NV12 assumes even sides), in output order.
fn planes(format: PixelFormat, w: u32, h: u32) -> Vec<Plane> {
    let plane = |offset, row_bytes, rows| Plane {
        offset,
        row_bytes,
        padded_row_bytes: padded(row_bytes),
        rows,
    };
    match format {
        PixelFormat::Rgba8 => vec![plane(0, 4 * w, h)],
        PixelFormat::Nv12 => {
            let y = plane(0, w, h);
            let uv_offset = u64::from(y.padded_row_bytes) * u64::from(h);
            vec![y, plane(uv_offset, w, h / 2)]
        }
    }
}

fn staging_bytes(w: u32, h: u32) -> u64 {
    [PixelFormat::Rgba8, PixelFormat::Nv12]
        .iter()
        .filter_map(|f| {
            planes(*f, w, h)
                .last()
                .map(|p| p.offset + u64::from(p.padded_row_bytes) * u64::from(p.rows))
        })
        .max()
        .unwrap_or(0)
}

/// `n` staging buffers big enough for either format.
pub(crate) fn make_staging(
    device: &wgpu::Device,
    width_px: u32,
    height_px: u32,
    n: usize,
) -> Vec<Staging> {
    (0..n)
        .map(|_| Staging {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: staging_bytes(width_px, height_px),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            }),
            state: Arc::new(AtomicU8::new(MAP_IDLE)),
            submission: None,
            format: PixelFormat::Rgba8,
        })
        .collect()
}

impl Renderer {
    /// Records the NV12 conversion (if asked) and the copies of the frame's planes into
    /// staging buffer `slot`. Errors if NV12 is asked of an odd-sized renderer.
    pub(crate) fn copy_to_staging(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        slot: usize,
        format: PixelFormat,
    ) -> Result<()> {
        let (w, h) = (self.options.width_px, self.options.height_px);
        let textures: Vec<&wgpu::Texture> = match format {
            PixelFormat::Rgba8 => vec![&self.output],
            PixelFormat::Nv12 => {
                let nv12 = self
                    .nv12
                    .as_ref()
                    .ok_or_else(|| RenderError::InvalidOption {
                        field: "width_px/height_px",
                        reason: format!("{w}x{h}: NV12 frames need even sides"),
                    })?;
                nv12.encode(encoder);
                vec![&nv12.y, &nv12.uv]
            }
        };
        let st = &mut self.staging[slot];
        st.format = format;
        for (tex, p) in textures.into_iter().zip(planes(format, w, h)) {
            encoder.copy_texture_to_buffer(
                tex.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &st.buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: p.offset,
                        bytes_per_row: Some(p.padded_row_bytes),
                        rows_per_image: Some(p.rows),
                    },
                },
                tex.size(),
            );
        }
        Ok(())
    }

    /// Asks for staging buffer `slot` to be mapped once submission `idx` is done.
    pub(crate) fn map_staging(&mut self, slot: usize, idx: wgpu::SubmissionIndex) {
        let st = &mut self.staging[slot];
        st.state.store(MAP_PENDING, Ordering::Release);
        let state = Arc::clone(&st.state);
        st.buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |r| {
                state.store(
                    if r.is_ok() { MAP_DONE } else { MAP_FAILED },
                    Ordering::Release,
                );
            });
        st.submission = Some(idx);
    }

    /// Waits for staging buffer `slot`, copies its planes (unpadded, one after the other)
    /// into `out`, unmaps it.
    pub(crate) fn take_staging(&mut self, slot: usize, out: &mut Vec<u8>) -> Result<()> {
        let gpu_err = |stage, details: String| RenderError::Gpu { stage, details };
        let (w, h) = (self.options.width_px, self.options.height_px);
        let st = &mut self.staging[slot];
        let submission_index = st.submission.take();
        while st.state.load(Ordering::Acquire) == MAP_PENDING {
            self.gpu
                .device
                .poll(wgpu::PollType::Wait {
                    submission_index: submission_index.clone(),
                    timeout: None,
                })
                .map_err(|e| gpu_err("poll", e.to_string()))?;
        }
        if st.state.swap(MAP_IDLE, Ordering::AcqRel) != MAP_DONE {
            return Err(gpu_err(
                "readback",
                "mapping the staging buffer failed".into(),
            ));
        }
        out.clear();
        out.reserve(st.format.frame_bytes(w, h));
        {
            let data = st
                .buffer
                .slice(..)
                .get_mapped_range()
                .map_err(|e| gpu_err("readback", format!("{e:?}")))?;
            for p in planes(st.format, w, h) {
                let (row, pad) = (p.row_bytes as usize, p.padded_row_bytes as usize);
                let start = p.offset as usize;
                let bytes = &data[start..start + pad * p.rows as usize];
                if row == pad {
                    out.extend_from_slice(bytes);
                } else {
                    for chunk in bytes.chunks_exact(pad) {
                        out.extend_from_slice(&chunk[..row]);
                    }
                }
            }
        }
        st.buffer.unmap();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_layouts_fit_the_staging_buffer() {
        for (w, h) in [(1280, 720), (16, 16), (322, 180), (1920, 1080)] {
            for f in [PixelFormat::Rgba8, PixelFormat::Nv12] {
                let ps = planes(f, w, h);
                let end = ps
                    .last()
                    .map(|p| p.offset + u64::from(p.padded_row_bytes) * u64::from(p.rows))
                    .unwrap();
                assert!(end <= staging_bytes(w, h));
                let unpadded: usize = ps.iter().map(|p| (p.row_bytes * p.rows) as usize).sum();
                assert_eq!(unpadded, f.frame_bytes(w, h));
                assert!(
                    ps.iter()
                        .all(|p| p.offset % 4 == 0 && p.padded_row_bytes % 256 == 0)
                );
            }
        }
    }
}
