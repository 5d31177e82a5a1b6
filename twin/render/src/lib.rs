//! # twin-render: offscreen pictures and videos of twin runs
//!
//! A wgpu renderer with no window and no surface. It draws the Robotarium arena from
//! straight above ([`View::Top`]) or through the overhead camera's calibrated, distorted
//! lens ([`View::Camera`]): floor, boundary walls, obstacles, chargers, an optional image
//! projected on the floor, reference markers, and GRITSBots with heading, LEDs and a real
//! DICT_4X4_50/100 ArUco marker on top, plus switchable overlays (trails, safety radius,
//! barrier-active halo, contact flashes, ids, time). Frames come back as RGBA8 and go to an
//! H.264 MP4 (an `ffmpeg` subprocess), a folder of PNGs, or memory. It runs on any Vulkan
//! or GL adapter, a real GPU or Mesa's lavapipe, with no code change.
//!
//! ```no_run
//! use twin_render::*;
//! let scene = SceneStatic::robotarium();
//! let options = RenderOptions::new(1280, 720, View::top());
//! let mut renderer = Renderer::new(&scene, &options)?;          // RenderError::NoAdapter if no GPU/lavapipe
//! let frames = demo::circling_robots(20, 90, 1.0 / 30.0);      // or the lead's log conversion
//! renderer.render(&frames[0])?.save_png("frame.png".as_ref())?;
//! let mut video = VideoEncoder::create("run.mp4".as_ref(), VideoSettings::h264(1280, 720, 30.0))?;
//! renderer.render_sequence(&frames, &mut video, &mut |done| eprint!("\r{done}"))?;
//! let summary = video.finish()?;                                // frames, duration_s
//! # Ok::<(), RenderError>(())
//! ```
//!
//! ## Layout
//! - [`scene`]: the input types, [`SceneStatic`] (once per run) and [`FrameState`] (per frame).
//! - [`options`]: [`RenderOptions`], [`View`], [`TopView`], [`Overlays`].
//! - [`camera`]: [`CameraModel`], the pinhole + plumb-bob model and its conventions.
//! - [`aruco`]: DICT_4X4_100 / DICT_4X4_50 bit patterns from `data/aruco_4x4_100.txt`.
//! - `view`: view -> clip matrices, the camera's pinhole intermediate and undistortion table.
//! - `draw`: scene and frame -> shape lists in painter's order; `shapes`: the instanced
//!   shape vocabulary; `font`: the glyph atlas; `shaders/`: WGSL.
//! - `gpu` ([`GpuContext`]), `pipelines` (one per shape kind), `setup` (textures, bind
//!   groups, the background drawn once), `renderer` ([`Renderer`], [`FrameImage`]),
//!   `encode` (one frame's passes), `readback` (staging buffers), `sequence` (pipelined
//!   [`Renderer::render_sequence`]), `yuv` (NV12 for the encoder, on the GPU); `robots`
//!   draws the GRITSBots.
//! - [`frames`]: [`FrameSink`], [`PixelFormat`], [`PngSequence`], [`CollectFrames`];
//!   [`video`]: [`VideoEncoder`] (ffmpeg, H.264 MP4).
//! - [`timing`]: which logged state each video frame shows; [`trails`]: trail history;
//!   [`demo`]: synthetic runs.
//!
//! ## Conventions
//! - World (arena) frame: metres, x right along the 3.2 m side, y along the 2 m side, z up
//!   from the floor; robot frame x forward, y left; angles in radians, counter-clockwise.
//! - Pixels: OpenCV's, `(u, v) = (0, 0)` is the centre of the top-left pixel, v down; frame
//!   buffers are sRGB RGBA8, row 0 first, `width * 4` bytes a row.
//! - The top view is a view from above, not a mirror image: world +x right, +y up.
//! - The camera model, its pose and the distortion direction are stated in [`camera`];
//!   the marker orientation on a robot (the printed right-hand edge faces the heading, the
//!   testbed's convention) in [`aruco::marker_up_rad`].
//! - Antialiasing is analytic (signed distances in the fragment shader, markers 4x4
//!   supersampled). The static layer is drawn once into a background texture that every
//!   frame starts from; in the camera view that background is rendered undistorted at 2x and
//!   warped through the lens model per pixel, and the per-frame shapes (robots, overlays)
//!   are distorted per vertex (exact at the vertices; an 11 cm robot is about 37 px, across which
//!   the lens model is affine to well under 0.1 px).

pub mod aruco;
pub mod camera;
pub mod demo;
mod draw;
mod encode;
mod error;
mod font;
pub mod frames;
mod gpu;
pub mod options;
mod pipelines;
mod readback;
mod renderer;
mod robots;
pub mod scene;
mod sequence;
mod setup;
mod shapes;
pub mod timing;
pub mod trails;
pub mod video;
mod view;
mod yuv;

pub use camera::{CameraModel, CameraPose, Distortion, Intrinsics};
pub use draw::{Skipped, palette};
pub use error::{RenderError, Result};
pub use frames::{CollectFrames, FrameSink, PixelFormat, PngSequence};
pub use gpu::GpuContext;
pub use options::{Overlays, RenderOptions, TopView, View};
pub use renderer::{FrameImage, Renderer};
pub use scene::{
    Charger, Color, FloorImage, FloorMarker, FrameState, Obstacle, Pose2, RectM, RobotKind,
    RobotState, SceneStatic, Wall,
};
pub use sequence::SequenceStats;
pub use video::{VideoEncoder, VideoSettings, VideoSummary};
