//! NV12 conversion on the GPU, so the video encoder gets 1.5 bytes a pixel it can use as
//! they are instead of RGBA it would convert on the CPU.

use crate::gpu::GpuContext;
use crate::pipelines;

const YUV_WGSL: &str = include_str!("shaders/yuv.wgsl");

/// The Y and CbCr planes and what draws them from the output texture.
pub(crate) struct Nv12 {
    pub y: wgpu::Texture,
    pub uv: wgpu::Texture,
    y_pipeline: wgpu::RenderPipeline,
    uv_pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
}

impl Nv12 {
    /// `None` for odd sizes (NV12 needs even ones). `output` must have been made with an
    /// `Rgba8Unorm` view format when [`GpuContext::has_view_formats`].
    pub fn new(gpu: &GpuContext, output: &wgpu::Texture) -> Option<Nv12> {
        let size = output.size();
        if size.width % 2 == 1 || size.height % 2 == 1 {
            return None;
        }
        let device = &gpu.device;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("nv12"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        // Read the sRGB bytes as they are where the device can view them as unorm; else
        // the shader encodes the decoded values again.
        let raw = gpu.has_view_formats();
        let view = output.create_view(&wgpu::TextureViewDescriptor {
            format: Some(if raw {
                wgpu::TextureFormat::Rgba8Unorm
            } else {
                output.format()
            }),
            ..Default::default()
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("nv12"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("yuv.wgsl"),
            source: wgpu::ShaderSource::Wgsl(YUV_WGSL.into()),
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("nv12"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |fs: &str, format: wgpu::TextureFormat| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(fs),
                layout: Some(&pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_full"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let (w, h) = (size.width, size.height);
        // Packed: RGBA8 targets a quarter as wide whose bytes are the planes' bytes (the fast
        // path on a software rasterizer); needs the raw view and a width divisible by 4.
        if raw && w % 4 == 0 {
            let rgba = wgpu::TextureFormat::Rgba8Unorm;
            return Some(Nv12 {
                y: pipelines::texture(device, "nv12 y", w / 4, h, rgba, usage),
                uv: pipelines::texture(device, "nv12 uv", w / 4, h / 2, rgba, usage),
                y_pipeline: pipeline("fs_y_packed", rgba),
                uv_pipeline: pipeline("fs_uv_packed", rgba),
                bind,
            });
        }
        Some(Nv12 {
            y: pipelines::texture(device, "nv12 y", w, h, wgpu::TextureFormat::R8Unorm, usage),
            uv: pipelines::texture(
                device,
                "nv12 uv",
                w / 2,
                h / 2,
                wgpu::TextureFormat::Rg8Unorm,
                usage,
            ),
            y_pipeline: pipeline(
                if raw { "fs_y_raw" } else { "fs_y" },
                wgpu::TextureFormat::R8Unorm,
            ),
            uv_pipeline: pipeline(
                if raw { "fs_uv_raw" } else { "fs_uv" },
                wgpu::TextureFormat::Rg8Unorm,
            ),
            bind,
        })
    }

    /// Records the two conversion passes (after the frame's passes).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        for (tex, pipeline) in [(&self.y, &self.y_pipeline), (&self.uv, &self.uv_pipeline)] {
            let view = tex.create_view(&Default::default());
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("nv12"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &self.bind, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}
