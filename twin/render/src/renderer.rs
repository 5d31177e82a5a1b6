//! [`Renderer`]: validated options and scene -> GPU resources, then one frame at a time
//! (draw, copy into a padded staging buffer, map, unpad).

use crate::draw::{self, Skipped, font_sizes_px};
use crate::encode::GrowBuffer;
use crate::error::{RenderError, Result};
use crate::font::FontAtlas;
use crate::frames::PixelFormat;
use crate::gpu::GpuContext;
use crate::options::RenderOptions;
use crate::pipelines::{self, Pipelines, TARGET_FORMAT};
use crate::readback::{Staging, make_staging};
use crate::scene::{FloorImage, FrameState, SceneStatic};
use crate::setup::{self, Shared};
use crate::shapes::ShapeList;
use crate::view::{Projection, screen_uniform};
use crate::yuv::Nv12;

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
        crate::frames::write_png(path, &self.rgba, self.width_px, self.height_px)
    }
}

/// Staging buffers in rotation (frames in flight in [`Renderer::render_sequence`]).
const STAGING_BUFFERS: usize = 3;

/// Renders frames of one scene with one set of options.
pub struct Renderer {
    pub(crate) gpu: GpuContext,
    pub(crate) options: RenderOptions,
    pub(crate) scene: SceneStatic,
    pub(crate) proj: Projection,
    pub(crate) font: FontAtlas,
    pub(crate) pipes: Pipelines,
    pub(crate) world_bg: wgpu::BindGroup,
    pub(crate) screen_bg: wgpu::BindGroup,
    pub(crate) output: wgpu::Texture,
    pub(crate) output_view: wgpu::TextureView,
    /// The static layer at the output size, drawn once; each frame starts as a copy of it.
    pub(crate) background: wgpu::Texture,
    /// NV12 planes for video (even sizes only).
    pub(crate) nv12: Option<Nv12>,
    pub(crate) dyn_world: GrowBuffer,
    pub(crate) dyn_screen: GrowBuffer,
    pub(crate) world_shapes: ShapeList,
    pub(crate) screen_shapes: ShapeList,
    pub(crate) staging: Vec<Staging>,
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
        let pipes = Pipelines::new(&gpu.device);
        let shared = Shared::new(&gpu, &font, scene);
        let world_bg = shared.bind(&gpu, &pipes, &proj.world_uniform());
        let screen_bg = shared.bind(
            &gpu,
            &pipes,
            &screen_uniform(options.width_px, options.height_px),
        );
        let size = (options.width_px, options.height_px);
        let background = setup::background(&gpu, &pipes, &shared, &proj, &static_layer, size);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::TEXTURE_BINDING;
        // Viewed as plain unorm, the NV12 pass reads the encoded bytes (no pow per pixel).
        let raw_view: &[wgpu::TextureFormat] = if gpu.has_view_formats() {
            &[wgpu::TextureFormat::Rgba8Unorm]
        } else {
            &[]
        };
        let output = pipelines::texture_with_views(
            &gpu.device,
            "output",
            size,
            TARGET_FORMAT,
            usage,
            raw_view,
        );
        let output_view = output.create_view(&Default::default());
        let nv12 = Nv12::new(&gpu, &output);
        let staging = make_staging(&gpu.device, size.0, size.1, STAGING_BUFFERS);
        Ok(Renderer {
            gpu,
            options: *options,
            scene: scene.clone(),
            proj,
            font,
            pipes,
            world_bg,
            screen_bg,
            output,
            output_view,
            background,
            nv12,
            dyn_world: GrowBuffer::default(),
            dyn_screen: GrowBuffer::default(),
            world_shapes: ShapeList::default(),
            screen_shapes: ShapeList::default(),
            staging,
            last_skipped: Skipped::default(),
        })
    }

    /// Replaces the image projected on the floor (`None`: none), as a
    /// projector's picture changes during a run; frames rendered after the
    /// call show it. Redraws the static layer (one pass).
    ///
    /// # Errors
    /// [`RenderError::InvalidScene`] for an image of the wrong size or extent.
    pub fn set_floor_image(&mut self, image: Option<FloorImage>) -> Result<()> {
        let mut scene = self.scene.clone();
        scene.floor_image = image;
        validate_scene(&scene, self.gpu.max_texture_side_px())?;
        let layer = draw::static_layer(&scene, &self.proj)?;
        let shared = Shared::new(&self.gpu, &self.font, &scene);
        self.world_bg = shared.bind(&self.gpu, &self.pipes, &self.proj.world_uniform());
        self.screen_bg = shared.bind(
            &self.gpu,
            &self.pipes,
            &screen_uniform(self.options.width_px, self.options.height_px),
        );
        let size = (self.options.width_px, self.options.height_px);
        self.background =
            setup::background(&self.gpu, &self.pipes, &shared, &self.proj, &layer, size);
        self.scene = scene;
        Ok(())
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
        let rgba = self.render_as(frame, PixelFormat::Rgba8)?;
        Ok(FrameImage {
            width_px: self.options.width_px,
            height_px: self.options.height_px,
            rgba,
            skipped_items: self.last_skipped,
        })
    }

    /// Renders `frame` and returns its pixels in `format` (e.g. NV12 for a video encoder).
    pub fn render_as(&mut self, frame: &FrameState, format: PixelFormat) -> Result<Vec<u8>> {
        let mut encoder = self.encode(frame)?;
        self.copy_to_staging(&mut encoder, 0, format)?;
        let idx = self.gpu.queue.submit([encoder.finish()]);
        self.map_staging(0, idx);
        let mut out = Vec::new();
        self.take_staging(0, &mut out)?;
        Ok(out)
    }

    /// Renders `frame` into the GPU texture only and waits for it (no readback), for timing.
    pub fn render_to_texture(&mut self, frame: &FrameState) -> Result<()> {
        let encoder = self.encode(frame)?;
        self.gpu.queue.submit([encoder.finish()]);
        self.gpu.wait_idle()
    }
}
