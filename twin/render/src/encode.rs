//! One frame's GPU work: build its shapes, upload them, copy the background into the
//! output and draw the world and screen layers over it. Shapes are drawn in runs of one
//! kind, each with that kind's pipeline, so painter's order is kept and every fragment runs
//! only its own shape's code.

use std::ops::Range;

use crate::draw::{self, palette};
use crate::error::{RenderError, Result};
use crate::gpu::GpuContext;
use crate::pipelines::Pipelines;
use crate::renderer::Renderer;
use crate::scene::FrameState;
use crate::shapes::{Shape, kind_runs};

const SHAPE_BYTES: u64 = std::mem::size_of::<Shape>() as u64;

/// A vertex buffer that grows to fit.
#[derive(Default)]
pub(crate) struct GrowBuffer {
    buffer: Option<wgpu::Buffer>,
    capacity_bytes: u64,
}

impl GrowBuffer {
    fn write(&mut self, gpu: &GpuContext, bytes: &[u8]) {
        let need = bytes.len() as u64;
        if need == 0 {
            return;
        }
        if need > self.capacity_bytes || self.buffer.is_none() {
            let cap = need.next_power_of_two().max(4096);
            self.buffer = Some(gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("shapes"),
                size: cap,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.capacity_bytes = cap;
        }
        if let Some(b) = &self.buffer {
            gpu.queue.write_buffer(b, 0, bytes);
        }
    }
}

pub(crate) fn draw_runs(
    pass: &mut wgpu::RenderPass<'_>,
    pipes: &Pipelines,
    buffer: &wgpu::Buffer,
    runs: &[(usize, Range<u32>)],
) {
    for (kind, r) in runs {
        let Some(pipeline) = pipes.shapes.get(*kind) else {
            continue;
        };
        pass.set_pipeline(pipeline);
        // A buffer slice per run instead of a first instance: works on every backend.
        pass.set_vertex_buffer(
            0,
            buffer.slice(u64::from(r.start) * SHAPE_BYTES..u64::from(r.end) * SHAPE_BYTES),
        );
        pass.draw(0..6, 0..r.end - r.start);
    }
}

/// A pass on `view` that clears it to the background colour or keeps what is there.
pub(crate) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    clear: bool,
) -> wgpu::RenderPass<'e> {
    let bg = palette::BACKGROUND.to_linear();
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("frame"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: if clear {
                    wgpu::LoadOp::Clear(wgpu::Color {
                        r: f64::from(bg[0]),
                        g: f64::from(bg[1]),
                        b: f64::from(bg[2]),
                        a: 1.0,
                    })
                } else {
                    wgpu::LoadOp::Load
                },
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

impl Renderer {
    /// Builds the frame's shapes, uploads them and records its render passes.
    /// Errors (before touching the GPU) when the frame has more shapes than one buffer holds.
    pub(crate) fn encode(&mut self, frame: &FrameState) -> Result<wgpu::CommandEncoder> {
        self.last_skipped = draw::frame_layers(
            &self.scene,
            frame,
            &self.options.overlays,
            &self.proj,
            &self.font,
            &mut self.world_shapes,
            &mut self.screen_shapes,
        );
        let max_bytes = self.gpu.device.limits().max_buffer_size;
        for list in [&self.world_shapes, &self.screen_shapes] {
            let bytes = list.shapes.len() as u64 * SHAPE_BYTES;
            if bytes > max_bytes {
                return Err(RenderError::InvalidScene {
                    field: "frame".into(),
                    reason: format!(
                        "{} shapes ({bytes} bytes) exceed the device's {max_bytes}-byte buffers; \
                         shorten the trails or draw fewer robots",
                        list.shapes.len()
                    ),
                });
            }
        }
        self.dyn_world
            .write(&self.gpu, bytemuck::cast_slice(&self.world_shapes.shapes));
        self.dyn_screen
            .write(&self.gpu, bytemuck::cast_slice(&self.screen_shapes.shapes));
        let world_runs = kind_runs(&self.world_shapes.shapes);
        let screen_runs = kind_runs(&self.screen_shapes.shapes);
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let pipes = &self.pipes;
        encoder.copy_texture_to_texture(
            self.background.as_image_copy(),
            self.output.as_image_copy(),
            self.background.size(),
        );
        {
            let mut pass = begin_pass(&mut encoder, &self.output_view, false);
            if let (Some(buf), false) = (&self.dyn_world.buffer, world_runs.is_empty()) {
                pass.set_bind_group(0, &self.world_bg, &[]);
                draw_runs(&mut pass, pipes, buf, &world_runs);
            }
            if let (Some(buf), false) = (&self.dyn_screen.buffer, screen_runs.is_empty()) {
                pass.set_bind_group(0, &self.screen_bg, &[]);
                draw_runs(&mut pass, pipes, buf, &screen_runs);
            }
        }
        Ok(encoder)
    }
}
