//! [`Renderer`]: validated options and scene -> GPU resources, then one frame at a time
//! (draw, copy into a padded staging buffer, map, unpad).

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use wgpu::util::DeviceExt;

use crate::draw::{self, Skipped, StaticLayer, font_sizes_px, palette};
use crate::error::{RenderError, Result};
use crate::font::FontAtlas;
use crate::gpu::GpuContext;
use crate::options::RenderOptions;
use crate::pipelines::{self, Pipelines, TARGET_FORMAT, ViewUniform, WarpUniform};
use crate::scene::{FrameState, SceneStatic};
use crate::shapes::ShapeList;
use crate::view::{CAMERA_SUPERSAMPLE, Projection, clip_from_pixel};

/// One rendered frame: sRGB RGBA8, rows top first, tightly packed (`width_px * 4` bytes).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameImage {
    pub width_px: u32,
    pub height_px: u32,
    pub rgba: Vec<u8>,
    /// What was in the frame but could not be drawn.
    pub skipped_items: Skipped,
}

impl FrameImage {
    /// The RGBA of pixel (x, y); `None` outside the image.
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        (x < self.width_px && y < self.height_px).then(|| {
            let i = ((y * self.width_px + x) * 4) as usize;
            [
                self.rgba[i],
                self.rgba[i + 1],
                self.rgba[i + 2],
                self.rgba[i + 3],
            ]
        })
    }

    /// Writes the frame as a PNG.
    pub fn save_png(&self, path: &std::path::Path) -> Result<()> {
        crate::video::write_png(path, &self.rgba, self.width_px, self.height_px)
    }
}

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

/// A vertex buffer that grows to fit.
#[derive(Default)]
struct GrowBuffer {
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

struct StaticBuffers {
    under: Option<(wgpu::Buffer, u32)>,
    fills: Option<(wgpu::Buffer, u32)>,
    over: Option<(wgpu::Buffer, u32)>,
}

/// Renders frames of one scene with one set of options.
pub struct Renderer {
    pub(crate) gpu: GpuContext,
    options: RenderOptions,
    scene: SceneStatic,
    proj: Projection,
    font: FontAtlas,
    pipes: Pipelines,
    world_bg: wgpu::BindGroup,
    screen_bg: wgpu::BindGroup,
    warp_bg: Option<wgpu::BindGroup>,
    output: wgpu::Texture,
    output_view: wgpu::TextureView,
    pinhole_view: Option<wgpu::TextureView>,
    statics: StaticBuffers,
    dyn_world: GrowBuffer,
    dyn_screen: GrowBuffer,
    world_shapes: ShapeList,
    screen_shapes: ShapeList,
    pub(crate) staging: Vec<Staging>,
    pub(crate) padded_row_bytes: u32,
    pub(crate) last_skipped: Skipped,
}

fn validate_scene(scene: &SceneStatic, max_side_px: u32) -> Result<()> {
    let bad = |field: &str, reason: String| RenderError::InvalidScene {
        field: field.to_string(),
        reason,
    };
    if !scene.arena.is_valid() {
        return Err(bad(
            "arena",
            format!("{:?} is empty or not finite", scene.arena),
        ));
    }
    for (field, v) in [
        ("robot_diameter_m", scene.robot_diameter_m),
        ("marker_side_m", scene.marker_side_m),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(field, format!("{v} must be finite and positive")));
        }
    }
    if !(scene.robot_height_m.is_finite() && scene.robot_height_m >= 0.0) {
        return Err(bad(
            "robot_height_m",
            format!("{} must be finite and >= 0", scene.robot_height_m),
        ));
    }
    if let Some(img) = &scene.floor_image {
        let want = u64::from(img.width_px) * u64::from(img.height_px) * 4;
        if img.width_px == 0 || img.height_px == 0 || img.rgba.len() as u64 != want {
            return Err(bad(
                "floor_image",
                format!(
                    "{}x{} needs {want} RGBA bytes, got {}",
                    img.width_px,
                    img.height_px,
                    img.rgba.len()
                ),
            ));
        }
        if img.width_px > max_side_px || img.height_px > max_side_px {
            return Err(bad(
                "floor_image",
                format!("larger than the device's {max_side_px} px limit"),
            ));
        }
        if !img.world_rect.is_valid() {
            return Err(bad(
                "floor_image.world_rect",
                format!("{:?} is empty or not finite", img.world_rect),
            ));
        }
    }
    Ok(())
}

impl Renderer {
    /// A renderer on the default GPU ([`GpuContext::new`]).
    pub fn new(scene: &SceneStatic, options: &RenderOptions) -> Result<Renderer> {
        Renderer::with_gpu(GpuContext::new()?, scene, options)
    }

    /// A renderer on a given device (several renderers can share one).
    pub fn with_gpu(
        gpu: GpuContext,
        scene: &SceneStatic,
        options: &RenderOptions,
    ) -> Result<Renderer> {
        options.validate()?;
        let max_side = gpu.max_texture_side_px();
        validate_scene(scene, max_side)?;
        let proj = Projection::new(options);
        if proj
            .world_width_px
            .max(proj.world_height_px)
            .max(options.width_px.max(options.height_px))
            > max_side
        {
            return Err(RenderError::InvalidOption {
                field: "width_px/height_px",
                reason: format!(
                    "the view needs textures larger than the device's {max_side} px limit"
                ),
            });
        }
        let static_layer = draw::static_layer(scene, &proj)?;
        let font = FontAtlas::new(&font_sizes_px(options.height_px))?;
        let device = &gpu.device;
        let pipes = Pipelines::new(device);
        let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
        let atlas = pipelines::texture(
            device,
            "font atlas",
            font.width_px,
            font.height_px,
            wgpu::TextureFormat::R8Unorm,
            usage,
        );
        pipelines::upload(&gpu.queue, &atlas, &font.coverage, 1);
        let floor = match &scene.floor_image {
            Some(img) => {
                let t = pipelines::texture(
                    device,
                    "floor image",
                    img.width_px,
                    img.height_px,
                    TARGET_FORMAT,
                    usage,
                );
                pipelines::upload(&gpu.queue, &t, &img.rgba, 4);
                t
            }
            None => {
                let t = pipelines::texture(device, "no floor image", 1, 1, TARGET_FORMAT, usage);
                pipelines::upload(&gpu.queue, &t, &[0; 4], 4);
                t
            }
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("linear"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let atlas_view = atlas.create_view(&Default::default());
        let floor_view = floor.create_view(&Default::default());
        let uniform = |label: &str, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let bind = |layout: &wgpu::BindGroupLayout,
                    buf: &wgpu::Buffer,
                    a: &wgpu::TextureView,
                    b: &wgpu::TextureView| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buf.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(a),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(b),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::Sampler(&sampler),
                    },
                ],
            })
        };
        let world_u = uniform(
            "world view",
            bytemuck::bytes_of(&ViewUniform {
                clip_from_layer: proj.clip_from_world,
                px_size: proj.m_per_world_px as f32,
                _pad: [0.0; 3],
            }),
        );
        let screen_u = uniform(
            "screen view",
            bytemuck::bytes_of(&ViewUniform {
                clip_from_layer: clip_from_pixel(options.width_px, options.height_px),
                px_size: 1.0,
                _pad: [0.0; 3],
            }),
        );
        let world_bg = bind(&pipes.layout, &world_u, &atlas_view, &floor_view);
        let screen_bg = bind(&pipes.layout, &screen_u, &atlas_view, &floor_view);
        let target_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let output = pipelines::texture(
            device,
            "output",
            options.width_px,
            options.height_px,
            TARGET_FORMAT,
            target_usage,
        );
        let output_view = output.create_view(&Default::default());
        let (pinhole_view, warp_bg) = match &proj.camera {
            Some((_, pin)) => {
                let pinhole = pipelines::texture(
                    device,
                    "pinhole",
                    pin.width_px,
                    pin.height_px,
                    TARGET_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                );
                let lut = pipelines::texture(
                    device,
                    "undistort lut",
                    options.width_px,
                    options.height_px,
                    wgpu::TextureFormat::Rg32Float,
                    usage,
                );
                pipelines::upload(
                    &gpu.queue,
                    &lut,
                    bytemuck::cast_slice(&proj.undistort_lut()),
                    8,
                );
                let tap = 0.5 * CAMERA_SUPERSAMPLE;
                let warp_u = uniform(
                    "warp",
                    bytemuck::bytes_of(&WarpUniform {
                        tap: [
                            (tap / f64::from(pin.width_px)) as f32,
                            (tap / f64::from(pin.height_px)) as f32,
                        ],
                        _pad: [0.0; 2],
                        background: palette::BACKGROUND.to_linear(),
                    }),
                );
                let pin_view = pinhole.create_view(&Default::default());
                let lut_view = lut.create_view(&Default::default());
                let bg = bind(&pipes.warp_layout, &warp_u, &lut_view, &pin_view);
                (Some(pin_view), Some(bg))
            }
            None => (None, None),
        };
        let statics = upload_static(&gpu, &static_layer);
        let padded_row_bytes = (options.width_px * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let staging = (0..3)
            .map(|_| Staging {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: u64::from(padded_row_bytes) * u64::from(options.height_px),
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                state: Arc::new(AtomicU8::new(MAP_IDLE)),
                submission: None,
            })
            .collect();
        Ok(Renderer {
            gpu,
            options: *options,
            scene: scene.clone(),
            proj,
            font,
            pipes,
            world_bg,
            screen_bg,
            warp_bg,
            output,
            output_view,
            pinhole_view,
            statics,
            dyn_world: GrowBuffer::default(),
            dyn_screen: GrowBuffer::default(),
            world_shapes: ShapeList::default(),
            screen_shapes: ShapeList::default(),
            staging,
            padded_row_bytes,
            last_skipped: Skipped::default(),
        })
    }

    #[must_use]
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    #[must_use]
    pub fn gpu(&self) -> &GpuContext {
        &self.gpu
    }

    /// World point -> output pixel (OpenCV convention) for this renderer's view.
    #[must_use]
    pub fn world_to_pixel(&self, p_m: [f64; 3]) -> Option<[f64; 2]> {
        self.proj.world_to_pixel(p_m)
    }

    /// Renders `frame` and returns its pixels.
    pub fn render(&mut self, frame: &FrameState) -> Result<FrameImage> {
        let mut encoder = self.encode(frame);
        self.copy_to_staging(&mut encoder, 0);
        let idx = self.gpu.queue.submit([encoder.finish()]);
        self.map_staging(0, idx);
        let mut rgba = Vec::new();
        self.take_staging(0, &mut rgba)?;
        Ok(FrameImage {
            width_px: self.options.width_px,
            height_px: self.options.height_px,
            rgba,
            skipped_items: self.last_skipped,
        })
    }

    /// Renders `frame` into the GPU texture only and waits for it (no readback), for timing.
    pub fn render_to_texture(&mut self, frame: &FrameState) -> Result<()> {
        let encoder = self.encode(frame);
        self.gpu.queue.submit([encoder.finish()]);
        self.gpu.wait_idle()
    }

    /// Builds the frame's shapes, uploads them and records its render passes.
    pub(crate) fn encode(&mut self, frame: &FrameState) -> wgpu::CommandEncoder {
        self.last_skipped = draw::frame_layers(
            &self.scene,
            frame,
            &self.options.overlays,
            &self.proj,
            &self.font,
            &mut self.world_shapes,
            &mut self.screen_shapes,
        );
        self.dyn_world
            .write(&self.gpu, bytemuck::cast_slice(&self.world_shapes.shapes));
        self.dyn_screen
            .write(&self.gpu, bytemuck::cast_slice(&self.screen_shapes.shapes));
        let n_world = self.world_shapes.shapes.len() as u32;
        let n_screen = self.screen_shapes.shapes.len() as u32;
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let bg = palette::BACKGROUND.to_linear();
        let clear = wgpu::Color {
            r: f64::from(bg[0]),
            g: f64::from(bg[1]),
            b: f64::from(bg[2]),
            a: 1.0,
        };
        let world_target = self.pinhole_view.as_ref().unwrap_or(&self.output_view);
        {
            let mut pass = begin_pass(&mut encoder, world_target, clear);
            pass.set_bind_group(0, &self.world_bg, &[]);
            let shapes = |pass: &mut wgpu::RenderPass<'_>, s: &Option<(wgpu::Buffer, u32)>| {
                if let Some((buf, n)) = s {
                    pass.set_pipeline(&self.pipes.shapes);
                    pass.set_vertex_buffer(0, buf.slice(..));
                    pass.draw(0..6, 0..*n);
                }
            };
            shapes(&mut pass, &self.statics.under);
            if let Some((buf, n)) = &self.statics.fills {
                pass.set_pipeline(&self.pipes.mesh);
                pass.set_vertex_buffer(0, buf.slice(..));
                pass.draw(0..*n, 0..1);
            }
            shapes(&mut pass, &self.statics.over);
            pass.set_pipeline(&self.pipes.shapes);
            if let (Some(buf), true) = (&self.dyn_world.buffer, n_world > 0) {
                pass.set_vertex_buffer(0, buf.slice(..));
                pass.draw(0..6, 0..n_world);
            }
            if self.warp_bg.is_none() {
                draw_screen(&mut pass, &self.screen_bg, &self.dyn_screen, n_screen);
            }
        }
        if let Some(warp_bg) = &self.warp_bg {
            let mut pass = begin_pass(&mut encoder, &self.output_view, clear);
            pass.set_pipeline(&self.pipes.warp);
            pass.set_bind_group(0, warp_bg, &[]);
            pass.draw(0..3, 0..1);
            pass.set_pipeline(&self.pipes.shapes);
            draw_screen(&mut pass, &self.screen_bg, &self.dyn_screen, n_screen);
        }
        encoder
    }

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

fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    clear: wgpu::Color,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("frame"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(clear),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

fn draw_screen(pass: &mut wgpu::RenderPass<'_>, bg: &wgpu::BindGroup, buf: &GrowBuffer, n: u32) {
    if let (Some(b), true) = (&buf.buffer, n > 0) {
        pass.set_bind_group(0, bg, &[]);
        pass.set_vertex_buffer(0, b.slice(..));
        pass.draw(0..6, 0..n);
    }
}

fn upload_static(gpu: &GpuContext, layer: &StaticLayer) -> StaticBuffers {
    let make = |label: &str, bytes: &[u8], n: usize| {
        (n > 0).then(|| {
            let buf = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytes,
                    usage: wgpu::BufferUsages::VERTEX,
                });
            (buf, n as u32)
        })
    };
    StaticBuffers {
        under: make(
            "static under",
            bytemuck::cast_slice(&layer.under.shapes),
            layer.under.shapes.len(),
        ),
        fills: make(
            "static fills",
            bytemuck::cast_slice(&layer.fills),
            layer.fills.len(),
        ),
        over: make(
            "static over",
            bytemuck::cast_slice(&layer.over.shapes),
            layer.over.shapes.len(),
        ),
    }
}
