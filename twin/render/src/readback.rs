//! Readback: the output texture is copied into one of a few staging buffers (rows padded to
//! 256 bytes), mapped once its submission is done, unpadded into a frame buffer and unmapped.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use crate::error::{RenderError, Result};
use crate::renderer::Renderer;

const MAP_IDLE: u8 = 0;
const MAP_PENDING: u8 = 1;
const MAP_DONE: u8 = 2;
const MAP_FAILED: u8 = 3;

/// A staging buffer the output texture is copied into, and its map state.
pub(crate) struct Staging {
    pub buffer: wgpu::Buffer,
    pub state: Arc<AtomicU8>,
    pub submission: Option<wgpu::SubmissionIndex>,
}

/// `n` staging buffers for `height_px` rows of `padded_row_bytes`.
pub(crate) fn make_staging(
    device: &wgpu::Device,
    padded_row_bytes: u32,
    height_px: u32,
    n: usize,
) -> Vec<Staging> {
    (0..n)
        .map(|_| Staging {
            buffer: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row_bytes) * u64::from(height_px),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            }),
            state: Arc::new(AtomicU8::new(MAP_IDLE)),
            submission: None,
        })
        .collect()
}

impl Renderer {
    /// Records the copy of the output texture into staging buffer `slot`.
    pub(crate) fn copy_to_staging(&self, encoder: &mut wgpu::CommandEncoder, slot: usize) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.output,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.staging[slot].buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row_bytes),
                    rows_per_image: Some(self.options.height_px),
                },
            },
            self.output.size(),
        );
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

    /// Waits for staging buffer `slot`, copies its rows (unpadded) into `out`, unmaps it.
    pub(crate) fn take_staging(&mut self, slot: usize, out: &mut Vec<u8>) -> Result<()> {
        let gpu_err = |stage, details: String| RenderError::Gpu { stage, details };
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
        let row = (self.options.width_px * 4) as usize;
        let padded = self.padded_row_bytes as usize;
        out.clear();
        out.reserve(row * self.options.height_px as usize);
        {
            let data = st
                .buffer
                .slice(..)
                .get_mapped_range()
                .map_err(|e| gpu_err("readback", format!("{e:?}")))?;
            if row == padded {
                out.extend_from_slice(&data[..row * self.options.height_px as usize]);
            } else {
                for chunk in data.chunks_exact(padded) {
                    out.extend_from_slice(&chunk[..row]);
                }
            }
        }
        st.buffer.unmap();
        Ok(())
    }
}
