//! Pipelines, bind group layouts and textures (created once per renderer).

use crate::shapes::{Kind, MeshVertex, Shape};

/// Colour format of every target: sRGB-encoded bytes, blending in linear light.
pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

const SHAPES_WGSL: &str = include_str!("shaders/shapes.wgsl");
const WARP_WGSL: &str = include_str!("shaders/warp.wgsl");

/// Uniform of the shapes shader (192 bytes); see `ViewUniform` in `shaders/shapes.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ViewUniform {
    pub clip_from_layer: [[f32; 4]; 4],
    pub camera_from_world: [[f32; 4]; 4],
    pub intrinsics: [f32; 4],
    pub dist: [f32; 4],
    pub extra: [f32; 4],
    pub px_size: f32,
    pub mode: u32,
    pub r2_max: f32,
    pub _pad: f32,
}

/// Uniform of the warp shader (32 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct WarpUniform {
    pub tap: [f32; 2],
    pub _pad: [f32; 2],
    pub background: [f32; 4],
}

pub struct Pipelines {
    /// One per [`Kind`], indexed by its discriminant.
    pub shapes: Vec<wgpu::RenderPipeline>,
    pub mesh: wgpu::RenderPipeline,
    pub warp: wgpu::RenderPipeline,
    pub layout: wgpu::BindGroupLayout,
    pub warp_layout: wgpu::BindGroupLayout,
}

fn texture_entry(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn layout_entries(first_filterable: bool) -> [wgpu::BindGroupLayoutEntry; 4] {
    [
        wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        },
        texture_entry(1, first_filterable),
        texture_entry(2, true),
        wgpu::BindGroupLayoutEntry {
            binding: 3,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
    ]
}

impl Pipelines {
    pub fn new(device: &wgpu::Device) -> Pipelines {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shapes"),
            entries: &layout_entries(true),
        });
        let warp_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("warp"),
            entries: &layout_entries(false),
        });
        let shapes_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shapes.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHAPES_WGSL.into()),
        });
        let warp_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("warp.wgsl"),
            source: wgpu::ShaderSource::Wgsl(WARP_WGSL.into()),
        });
        let pl = |bgl: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(bgl)],
                immediate_size: 0,
            })
        };
        let shapes_layout = pl(&layout);
        let warp_pl = pl(&warp_layout);
        let blend = Some(wgpu::BlendState::ALPHA_BLENDING);
        let make = |label: &str,
                    module: &wgpu::ShaderModule,
                    layout: &wgpu::PipelineLayout,
                    vs: &str,
                    fs: &str,
                    buffers: &[Option<wgpu::VertexBufferLayout>],
                    blend: Option<wgpu::BlendState>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: TARGET_FORMAT,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let shape_attrs = wgpu::vertex_attr_array![
            0 => Float32x2, 1 => Float32x2, 2 => Float32x2, 3 => Float32,
            4 => Uint32, 5 => Float32x4, 6 => Float32x4
        ];
        let shapes = Kind::ALL
            .iter()
            .map(|kind| {
                make(
                    kind.fragment_entry(),
                    &shapes_module,
                    &shapes_layout,
                    "vs_shape",
                    kind.fragment_entry(),
                    &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Shape>() as u64,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes: &shape_attrs,
                    })],
                    blend,
                )
            })
            .collect();
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let mut mesh_attrs = mesh_attrs;
        mesh_attrs[1].offset = 16;
        let mesh = make(
            "mesh",
            &shapes_module,
            &shapes_layout,
            "vs_mesh",
            "fs_mesh",
            &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &mesh_attrs,
            })],
            blend,
        );
        let warp = make(
            "warp",
            &warp_module,
            &warp_pl,
            "vs_full",
            "fs_warp",
            &[],
            None,
        );
        Pipelines {
            shapes,
            mesh,
            warp,
            layout,
            warp_layout,
        }
    }
}

/// A 2D texture with one mip level.
pub fn texture(
    device: &wgpu::Device,
    label: &str,
    width_px: u32,
    height_px: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    texture_with_views(device, label, (width_px, height_px), format, usage, &[])
}

/// A 2D texture with one mip level that may also be viewed as `view_formats`.
pub fn texture_with_views(
    device: &wgpu::Device,
    label: &str,
    (width_px, height_px): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    view_formats: &[wgpu::TextureFormat],
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: width_px,
            height: height_px,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats,
    })
}

/// Uploads tightly packed texels (`bytes_per_px` each) into `tex`.
pub fn upload(queue: &wgpu::Queue, tex: &wgpu::Texture, data: &[u8], bytes_per_px: u32) {
    let size = tex.size();
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        data,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(size.width * bytes_per_px),
            rows_per_image: Some(size.height),
        },
        size,
    );
}
