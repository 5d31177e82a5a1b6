//! GPU resources made once per renderer: textures, uniforms, bind groups, and the
//! background (the static layer drawn once; through the lens model for the camera view).

use wgpu::util::DeviceExt;

use crate::draw::{StaticLayer, palette};
use crate::encode::{begin_pass, draw_runs};
use crate::font::FontAtlas;
use crate::gpu::GpuContext;
use crate::pipelines::{self, Pipelines, TARGET_FORMAT, ViewUniform, WarpUniform};
use crate::scene::SceneStatic;
use crate::shapes::{MeshVertex, Shape, kind_runs};
use crate::view::{CAMERA_SUPERSAMPLE, Projection};

/// Textures and the sampler every shapes bind group shares.
pub(crate) struct Shared {
    atlas_view: wgpu::TextureView,
    floor_view: wgpu::TextureView,
    sampler: wgpu::Sampler,
}

const SAMPLED: wgpu::TextureUsages =
    wgpu::TextureUsages::TEXTURE_BINDING.union(wgpu::TextureUsages::COPY_DST);

impl Shared {
    pub fn new(gpu: &GpuContext, font: &FontAtlas, scene: &SceneStatic) -> Shared {
        let device = &gpu.device;
        let atlas = pipelines::texture(
            device,
            "font atlas",
            font.width_px,
            font.height_px,
            wgpu::TextureFormat::R8Unorm,
            SAMPLED,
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
                    SAMPLED,
                );
                pipelines::upload(&gpu.queue, &t, &img.rgba, 4);
                t
            }
            None => {
                let t = pipelines::texture(device, "no floor image", 1, 1, TARGET_FORMAT, SAMPLED);
                pipelines::upload(&gpu.queue, &t, &[0; 4], 4);
                t
            }
        };
        Shared {
            atlas_view: atlas.create_view(&Default::default()),
            floor_view: floor.create_view(&Default::default()),
            sampler: device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("linear"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            }),
        }
    }

    /// A shapes bind group for `uniform`.
    pub fn bind(
        &self,
        gpu: &GpuContext,
        pipes: &Pipelines,
        uniform: &ViewUniform,
    ) -> wgpu::BindGroup {
        let buf = uniform_buffer(gpu, bytemuck::bytes_of(uniform));
        bind_group(
            gpu,
            &pipes.layout,
            &buf,
            &self.atlas_view,
            &self.floor_view,
            &self.sampler,
        )
    }
}

fn uniform_buffer(gpu: &GpuContext, bytes: &[u8]) -> wgpu::Buffer {
    gpu.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("uniform"),
            contents: bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        })
}

fn bind_group(
    gpu: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    buf: &wgpu::Buffer,
    a: &wgpu::TextureView,
    b: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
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
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// Draws the static layer once into a new `width x height` texture with `usage`.
fn draw_static(
    gpu: &GpuContext,
    pipes: &Pipelines,
    bg: &wgpu::BindGroup,
    layer: &StaticLayer,
    size_px: (u32, u32),
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    let tex = pipelines::texture(
        &gpu.device,
        "static layer",
        size_px.0,
        size_px.1,
        TARGET_FORMAT,
        usage,
    );
    let view = tex.create_view(&Default::default());
    let buffer = |label: &str, bytes: &[u8]| {
        gpu.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::VERTEX,
            })
    };
    enum Part<'a> {
        Mesh(&'a [MeshVertex]),
        Shapes(&'a [Shape]),
    }
    let parts = [
        Part::Mesh(&layer.floor),
        Part::Shapes(&layer.under.shapes),
        Part::Mesh(&layer.fills),
        Part::Shapes(&layer.over.shapes),
    ];
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("static layer"),
        });
    {
        let mut pass = begin_pass(&mut encoder, &view, true);
        pass.set_bind_group(0, bg, &[]);
        for part in parts {
            match part {
                Part::Mesh(v) if !v.is_empty() => {
                    let buf = buffer("static mesh", bytemuck::cast_slice(v));
                    pass.set_pipeline(&pipes.mesh);
                    pass.set_vertex_buffer(0, buf.slice(..));
                    pass.draw(0..v.len() as u32, 0..1);
                }
                Part::Shapes(s) if !s.is_empty() => {
                    let buf = buffer("static shapes", bytemuck::cast_slice(s));
                    draw_runs(&mut pass, pipes, &buf, &kind_runs(s));
                }
                _ => {}
            }
        }
    }
    gpu.queue.submit([encoder.finish()]);
    tex
}

/// The static layer at the output size, as each frame starts. The top view draws it
/// directly; the camera view draws it into the supersampled pinhole image and warps that
/// through the lens model (exact per pixel).
pub(crate) fn background(
    gpu: &GpuContext,
    pipes: &Pipelines,
    shared: &Shared,
    proj: &Projection,
    layer: &StaticLayer,
    output_size_px: (u32, u32),
) -> wgpu::Texture {
    let bg = shared.bind(gpu, pipes, &proj.background_uniform());
    let final_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    let Some((_, pin)) = &proj.camera else {
        return draw_static(gpu, pipes, &bg, layer, output_size_px, final_usage);
    };
    let pin_usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let pinhole = draw_static(
        gpu,
        pipes,
        &bg,
        layer,
        (pin.width_px, pin.height_px),
        pin_usage,
    );
    let (w, h) = output_size_px;
    let lut = pipelines::texture(
        &gpu.device,
        "undistort lut",
        w,
        h,
        wgpu::TextureFormat::Rg32Float,
        SAMPLED,
    );
    pipelines::upload(
        &gpu.queue,
        &lut,
        bytemuck::cast_slice(&proj.undistort_lut()),
        8,
    );
    let tap = 0.5 * CAMERA_SUPERSAMPLE;
    let warp_u = uniform_buffer(
        gpu,
        bytemuck::bytes_of(&WarpUniform {
            tap: [
                (tap / f64::from(pin.width_px)) as f32,
                (tap / f64::from(pin.height_px)) as f32,
            ],
            _pad: [0.0; 2],
            background: palette::BACKGROUND.to_linear(),
        }),
    );
    let lut_view = lut.create_view(&Default::default());
    let pin_view = pinhole.create_view(&Default::default());
    let warp_bg = bind_group(
        gpu,
        &pipes.warp_layout,
        &warp_u,
        &lut_view,
        &pin_view,
        &shared.sampler,
    );
    let out = pipelines::texture(&gpu.device, "background", w, h, TARGET_FORMAT, final_usage);
    let out_view = out.create_view(&Default::default());
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("warp"),
        });
    {
        let mut pass = begin_pass(&mut encoder, &out_view, true);
        pass.set_pipeline(&pipes.warp);
        pass.set_bind_group(0, &warp_bg, &[]);
        pass.draw(0..3, 0..1);
    }
    gpu.queue.submit([encoder.finish()]);
    out
}
