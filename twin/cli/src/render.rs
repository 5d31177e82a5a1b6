//! `twin render <log.mcap>`: a video (H.264 MP4) and/or PNG frames of a run,
//! drawn from its MCAP log with `twin-render` (no simulation). `twin run
//! --video` calls [`render_log`] on the log it has just written.
//!
//! Video frame `k` at `--fps` shows the latest logged step at or before
//! `k / fps` (`twin_render::timing`), so the video lasts as long as the run
//! and has `round(steps * dt * fps)` frames. Robots are drawn at their true
//! poses, with their ArUco marker, the palette colour of their id (virtual
//! robots translucent with a dashed outline in a mixed run), a halo
//! while the safety filter changed (or braked) their command, a red flash
//! and the contact points while in contact, and a trail of past positions
//! (kept from every logged step, not only the frames shown).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use twin_core::scene::RobotKind as SceneRobotKind;
use twin_record::schema::{Battery, Body, ChargerState, ObstacleInfo, RunInfo};
use twin_record::{Frame, LogReader};
use twin_render::scene::{boundary_walls, robotarium_reference_markers};
use twin_render::timing::frame_schedule;
use twin_render::trails::TrailRecorder;
use twin_render::{
    Charger, Color, FrameSink, FrameState, Obstacle, PixelFormat, PngSequence, Pose2, RectM,
    RenderError, RenderOptions, Renderer, RobotKind, RobotState, SceneStatic, TopView,
    VideoEncoder, VideoSettings, View, Wall,
};

use crate::Failure;

/// The overhead camera's view or a view from straight above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ViewArg {
    /// Orthographic, from straight above, the arena and its walls filling the image.
    Top,
    /// The testbed's overhead camera with its calibrated lens distortion.
    Camera,
}

#[derive(Args)]
pub struct RenderArgs {
    /// The run's MCAP log (`<out>/run.mcap` of `twin run`).
    log: PathBuf,
    /// Write an H.264 MP4 video to this file (default, without --png: the
    /// log's path with the extension `.mp4`).
    #[arg(short = 'o', long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Image width in pixels (even for a video).
    #[arg(long, default_value_t = 1280)]
    width: u32,
    /// Image height in pixels (even for a video).
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Video frames per second (each shows the latest logged step).
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Which view to draw.
    #[arg(long, value_enum, default_value_t = ViewArg::Top)]
    view: ViewArg,
    /// Write the frames as PNGs (`frame_000000.png`, ...) into this folder.
    #[arg(long, value_name = "DIR")]
    png: Option<PathBuf>,
}

/// What to render from a log and where to.
#[derive(Debug, Clone)]
pub struct RenderJob {
    pub video: Option<PathBuf>,
    pub png: Option<PathBuf>,
    pub width_px: u32,
    pub height_px: u32,
    pub fps: f64,
    pub view: ViewArg,
}

impl RenderJob {
    /// A 1280 x 720, 30 fps top-view video (what `twin run --video` makes).
    #[must_use]
    pub fn video(path: PathBuf) -> Self {
        Self {
            video: Some(path),
            png: None,
            width_px: 1280,
            height_px: 720,
            fps: 30.0,
            view: ViewArg::Top,
        }
    }
}

/// What [`render_log`] wrote.
#[derive(Debug, Clone)]
pub struct RenderSummary {
    pub frames: u64,
    /// Steps of the log (of its complete chunks, if it was cut short).
    pub steps: u64,
    /// The log was cut short (rendered up to its last complete chunk).
    pub cut_short: bool,
    /// The video's path, the PNG folder with its count.
    pub files: Vec<String>,
    pub wall_s: f64,
    pub adapter: String,
    /// Robots with non-finite poses (not drawn), summed over frames.
    pub skipped_robots: u64,
}

impl RenderSummary {
    /// The lines `twin render` and `twin run --video` print.
    #[must_use]
    pub fn text(&self, log: &Path) -> String {
        let mut s = format!(
            "rendered {} frames from {} steps of {} in {:.1} s ({:.1} frames/s, {}){}\n",
            self.frames,
            self.steps,
            log.display(),
            self.wall_s,
            self.frames as f64 / self.wall_s.max(1e-9),
            self.adapter,
            if self.cut_short {
                ": the log was cut short, rendered up to its last complete chunk"
            } else {
                ""
            }
        );
        if self.skipped_robots > 0 {
            s += &format!(
                "  {} robot poses were not finite and not drawn\n",
                self.skipped_robots
            );
        }
        s += &format!("  files: {}\n", self.files.join(", "));
        s
    }
}

pub fn render(args: &RenderArgs) -> Result<(), Failure> {
    let video = match (&args.output, &args.png) {
        (None, None) => Some(args.log.with_extension("mp4")),
        (o, _) => o.clone(),
    };
    let job = RenderJob {
        video,
        png: args.png.clone(),
        width_px: args.width,
        height_px: args.height,
        fps: args.fps,
        view: args.view,
    };
    let summary = render_log(&args.log, &job)?;
    print!("{}", summary.text(&args.log));
    Ok(())
}

/// A render error as a [`Failure`]: bad options or scene data are the
/// user's input, the rest (no adapter, ffmpeg, I/O) failed while running.
fn failure(e: RenderError) -> Failure {
    match e {
        RenderError::InvalidOption { .. }
        | RenderError::InvalidScene { .. }
        | RenderError::UnknownMarker { .. } => Failure::input(e),
        RenderError::NoAdapter { .. } | RenderError::RequestDevice { .. } => {
            Failure::run(format!("cannot render: {e}"))
        }
        e => Failure::run(e),
    }
}

/// Frames are converted and rendered this many at a time (a long run is
/// never held in memory as frames).
const BATCH: usize = 128;

/// Renders the log at `log` as `job` asks.
///
/// # Errors
/// The log does not read ([`Failure::input`]), the options are invalid
/// ([`Failure::input`]), or rendering or encoding failed ([`Failure::run`]).
pub fn render_log(log: &Path, job: &RenderJob) -> Result<RenderSummary, Failure> {
    let start = Instant::now();
    if job.video.is_none() && job.png.is_none() {
        return Err(Failure::input(
            "nothing to write: give -o FILE and/or --png DIR",
        ));
    }
    if !(job.fps.is_finite() && job.fps > 0.0 && job.fps <= 1000.0) {
        return Err(Failure::input(format!(
            "--fps {} must be in (0, 1000]",
            job.fps
        )));
    }
    if job.video.is_some() && (job.width_px % 2 == 1 || job.height_px % 2 == 1) {
        return Err(Failure::input(format!(
            "{}x{}: an H.264 video needs an even width and height",
            job.width_px, job.height_px
        )));
    }
    let bad_log = |e: twin_record::ReadError| Failure::input(format!("{}: {e}", log.display()));
    let reader = LogReader::open(log).map_err(bad_log)?;
    let info = reader.info();

    // Pass 1: the steps' times, for the schedule of video frames.
    let mut times = Vec::with_capacity(usize::try_from(info.steps).unwrap_or(0));
    for f in reader.frames() {
        times.push(f.map_err(bad_log)?.time_s);
    }
    if times.is_empty() {
        return Err(Failure::input(format!(
            "{}: the log has no complete step to render{}",
            log.display(),
            if reader.is_complete() {
                ""
            } else {
                " (it was cut short before its first chunk)"
            }
        )));
    }
    let schedule = frame_schedule(&times, info.dt_s, job.fps);
    if schedule.is_empty() {
        return Err(Failure::input(format!(
            "{}: the log's step times are not increasing (dt {} s)",
            log.display(),
            info.dt_s
        )));
    }

    let scene = scene_static(info);
    let view = match job.view {
        ViewArg::Top => View::Top(TopView {
            fit_m: scene.arena.grown(0.08),
        }),
        ViewArg::Camera => View::camera(),
    };
    let options = RenderOptions::new(job.width_px, job.height_px, view);
    let mut renderer = Renderer::new(&scene, &options).map_err(failure)?;
    let adapter = {
        let a = &renderer.gpu().adapter_info;
        format!("{} ({:?})", a.name, a.backend)
    };

    let mut sinks = Sinks::create(job)?;
    // What a script drew on its figure, shown on the floor as the testbed's
    // projector shows it, from the step it was drawn at.
    let figures = reader.figures().map_err(bad_log)?;
    let mut next_figure = 0usize;
    let looks = robot_looks(info);
    let mut trails = TrailRecorder::new(150, 0.01);
    let bar = progress_bar(schedule.len() as u64);
    let mut done = 0u64;
    let mut skipped_robots = 0u64;
    let mut batch: Vec<FrameState> = Vec::with_capacity(BATCH);
    let mut next = 0usize; // next video frame of the schedule
    let mut flush = |batch: &mut Vec<FrameState>,
                     renderer: &mut Renderer,
                     sinks: &mut Sinks|
     -> Result<(), Failure> {
        let base = done;
        let stats = renderer
            .render_sequence(batch.iter(), sinks.sink(), &mut |n| {
                bar.set_position(base + n);
            })
            .map_err(failure)?;
        done += stats.frames;
        skipped_robots += u64::from(stats.skipped_items.robots);
        batch.clear();
        Ok(())
    };
    // The batteries as last logged (`/twin/battery` is not in every step).
    let mut power: Option<Battery<'static>> = None;
    // Pass 2: every step feeds the trails; the scheduled ones are drawn.
    for (i, f) in reader.frames().enumerate() {
        let f = f.map_err(bad_log)?;
        if let Some(b) = &f.battery {
            power = Some(b.clone().into_owned());
        }
        let mut state = frame_state(&looks, &f, power.as_ref());
        trails.record(&mut state);
        if next < schedule.len() && schedule[next] == i {
            let mut due = None;
            while next_figure < figures.len() && figures[next_figure].time_s <= f.time_s + 1e-9 {
                due = Some(&figures[next_figure]);
                next_figure += 1;
            }
            if let Some(fig) = due {
                flush(&mut batch, &mut renderer, &mut sinks)?;
                let [x0, x1, y0, y1] = fig.extent_m;
                let rect = twin_render::RectM {
                    x_min_m: x0,
                    x_max_m: x1,
                    y_min_m: y0,
                    y_max_m: y1,
                };
                let image = twin_render::FloorImage::from_png(&fig.png, rect).map_err(failure)?;
                renderer.set_floor_image(Some(image)).map_err(failure)?;
            }
        }
        while next < schedule.len() && schedule[next] == i {
            batch.push(state.clone());
            next += 1;
            if batch.len() == BATCH {
                flush(&mut batch, &mut renderer, &mut sinks)?;
            }
        }
        if next == schedule.len() {
            break;
        }
    }
    flush(&mut batch, &mut renderer, &mut sinks)?;
    bar.finish_and_clear();
    let files = sinks.finish()?;
    Ok(RenderSummary {
        frames: done,
        steps: times.len() as u64,
        cut_short: !reader.is_complete(),
        files,
        wall_s: start.elapsed().as_secs_f64(),
        adapter,
        skipped_robots,
    })
}

/// The video encoder and/or the PNG folder.
struct Sinks {
    video: Option<VideoEncoder>,
    png: Option<PngSequence>,
    png_dir: Option<PathBuf>,
}

impl Sinks {
    fn create(job: &RenderJob) -> Result<Self, Failure> {
        let png = job
            .png
            .as_ref()
            .map(|d| PngSequence::create(d, job.width_px, job.height_px))
            .transpose()
            .map_err(failure)?;
        let video = job
            .video
            .as_ref()
            .map(|p| {
                if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| {
                        Failure::run(format!("cannot create the folder {}: {e}", dir.display()))
                    })?;
                }
                let mut settings = VideoSettings::h264(job.width_px, job.height_px, job.fps);
                // With PNGs too, both take RGBA (ffmpeg converts); alone,
                // the video takes NV12 converted on the GPU.
                if png.is_some() {
                    settings.input = PixelFormat::Rgba8;
                }
                VideoEncoder::create(p, settings).map_err(failure)
            })
            .transpose()?;
        Ok(Self {
            video,
            png,
            png_dir: job.png.clone(),
        })
    }

    fn sink(&mut self) -> &mut dyn FrameSink {
        self
    }

    /// Waits for the encoder and the PNG writer; the files written.
    fn finish(self) -> Result<Vec<String>, Failure> {
        let mut files = Vec::new();
        if let Some(v) = self.video {
            let summary = v.finish().map_err(failure)?;
            files.push(summary.path.display().to_string());
        }
        if let (Some(p), Some(dir)) = (self.png, self.png_dir) {
            let n = p.finish().map_err(failure)?;
            files.push(format!(
                "{} ({n} PNGs, frame_000000.png to frame_{:06}.png)",
                dir.display(),
                n.saturating_sub(1)
            ));
        }
        Ok(files)
    }
}

impl FrameSink for Sinks {
    fn push_frame(&mut self, frame: Vec<u8>) -> twin_render::Result<()> {
        match (&mut self.video, &mut self.png) {
            (Some(v), Some(p)) => {
                p.push_frame(frame.clone())?;
                v.push_frame(frame)
            }
            (Some(v), None) => v.push_frame(frame),
            (None, Some(p)) => p.push_frame(frame),
            (None, None) => Ok(()),
        }
    }

    fn pixel_format(&self) -> PixelFormat {
        match (&self.video, &self.png) {
            (Some(v), None) => v.pixel_format(),
            _ => PixelFormat::Rgba8,
        }
    }

    fn spare_buffer(&mut self) -> Option<Vec<u8>> {
        match (&mut self.video, &mut self.png) {
            (Some(v), None) => v.spare_buffer(),
            (None, Some(p)) => p.spare_buffer(),
            _ => None,
        }
    }
}

/// The static scene of the run: arena, walls, obstacles, chargers, the
/// reference markers that lie in the arena, the robots' size.
#[must_use]
pub fn scene_static(info: &RunInfo) -> SceneStatic {
    let [x_min_m, x_max_m, y_min_m, y_max_m] = info.arena.boundary;
    let arena = RectM {
        x_min_m,
        x_max_m,
        y_min_m,
        y_max_m,
    };
    let walls: Vec<Wall> = if info.arena.walls {
        boundary_walls(&arena, 0.02)
    } else {
        Vec::new()
    };
    let obstacles = info
        .obstacles
        .iter()
        .map(|o| match o {
            ObstacleInfo::Segment { a, b } => Obstacle::Segment {
                a_m: *a,
                b_m: *b,
                thickness_m: 0.02,
            },
            ObstacleInfo::Polygon { points } => Obstacle::Polygon {
                vertices_m: points.clone(),
            },
            ObstacleInfo::Point { p, radius_m } => Obstacle::Circle {
                centre_m: *p,
                radius_m: *radius_m,
            },
        })
        .collect();
    let chargers = info
        .chargers
        .iter()
        .map(|c| Charger {
            centre_m: c.position,
            side_m: 0.1,
        })
        .collect();
    let diameter_m = if info.model.diameter_m.is_finite() && info.model.diameter_m > 0.0 {
        info.model.diameter_m
    } else {
        0.11
    };
    let inside = |p: [f64; 2]| {
        p[0] > arena.x_min_m && p[0] < arena.x_max_m && p[1] > arena.y_min_m && p[1] < arena.y_max_m
    };
    SceneStatic {
        arena,
        walls,
        obstacles,
        chargers,
        floor_image: None,
        reference_markers: robotarium_reference_markers(0.036)
            .into_iter()
            .filter(|m| inside(m.centre_m))
            .collect(),
        robot_diameter_m: diameter_m,
        // The GRITSBot X's 36 mm marker, scaled down on smaller robots.
        marker_side_m: 0.036 * (diameter_m / 0.11).min(1.0),
        // Markers on top of the robot (twin track's default marker height),
        // for the camera view's parallax.
        robot_height_m: 0.06,
    }
}

/// What does not change about a robot from frame to frame.
struct RobotLook {
    id: u32,
    marker: Option<u32>,
    kind: RobotKind,
    color: Color,
    safety_radius_m: f64,
}

/// `D_s / 2` of the run, as rerun draws it: from the run info.
fn safety_radius_m(info: &RunInfo) -> f64 {
    twin_rerun::safety_radius_m(info)
}

/// How each robot looks. Virtual robots are drawn as such (translucent,
/// dashed outline) only in a mixed run, beside physical ones; a run of the
/// twin alone shows its robots as the testbed would.
fn robot_looks(info: &RunInfo) -> Vec<RobotLook> {
    let safety_radius_m = safety_radius_m(info);
    let mixed = info
        .robots
        .iter()
        .any(|r| r.kind == SceneRobotKind::Physical);
    info.robots
        .iter()
        .map(|r| RobotLook {
            id: r.id.get(),
            // DICT_4X4_100 has ids 0..100; others are drawn without a marker.
            marker: (r.marker < 100).then_some(r.marker),
            kind: match r.kind {
                SceneRobotKind::Virtual if mixed => RobotKind::Virtual,
                _ => RobotKind::Physical,
            },
            color: Color::palette(r.id.get()),
            safety_radius_m,
        })
        .collect()
}

/// A robot's two LEDs show its battery in the video: the first its state
/// of charge (green from 50 %, amber from 20 %, red below, off when cut
/// off), the second its charger (blue charging, green charged, red
/// "charging failed", off unplugged). Both off in runs without batteries.
fn battery_leds(b: Option<&Battery<'_>>, i: usize) -> [Color; 2] {
    let Some(b) = b else {
        return [Color::OFF; 2];
    };
    let soc = b.soc.get(i).copied().unwrap_or(f64::NAN);
    let cut_off = b.cut_off.get(i).copied().unwrap_or(false);
    let level = if cut_off || !soc.is_finite() {
        Color::OFF
    } else if soc >= 0.5 {
        Color::rgb(40, 220, 60)
    } else if soc >= 0.2 {
        Color::rgb(255, 170, 0)
    } else {
        Color::rgb(230, 30, 30)
    };
    let charger = match b.charger.get(i) {
        Some(ChargerState::Charging) => Color::rgb(40, 120, 255),
        Some(ChargerState::Charged) => Color::rgb(40, 220, 60),
        Some(ChargerState::Fault) => Color::rgb(230, 30, 30),
        _ => Color::OFF,
    };
    [level, charger]
}

/// One logged step as the renderer's frame (trails empty: the caller's
/// [`TrailRecorder`] fills them), the LEDs lit by the batteries `power`
/// as last logged.
fn frame_state(looks: &[RobotLook], f: &Frame<'_>, power: Option<&Battery<'_>>) -> FrameState {
    let mut robots: Vec<RobotState> = looks
        .iter()
        .enumerate()
        .map(|(i, look)| {
            let [x, y, theta] = f.true_poses.get(i).copied().unwrap_or([f64::NAN; 3]);
            let flag = |v: &[bool]| v.get(i).copied().unwrap_or(false);
            RobotState {
                id: look.id,
                marker_id: look.marker,
                pose: Pose2::new(x, y, theta),
                color: look.color,
                leds: battery_leds(power, i),
                kind: look.kind,
                safety_radius_m: look.safety_radius_m,
                barrier_active: flag(&f.barrier.modified) || flag(&f.barrier.braked),
                in_contact: flag(&f.contacts.in_contact),
                contact_points_m: Vec::new(),
                trail_m: Vec::new(),
            }
        })
        .collect();
    // A robot held by an active row: both robots of a pair row.
    for a in f.barrier.active.iter() {
        let other = (a.kind == "pair").then_some(a.j).flatten();
        for i in std::iter::once(a.i).chain(other) {
            if let Some(r) = robots.get_mut(i as usize) {
                r.barrier_active = true;
            }
        }
    }
    for c in f.contacts.contacts.iter() {
        for body in [c.a, c.b] {
            if let Body::Robot(i) = body
                && let Some(r) = robots.get_mut(i as usize)
            {
                r.in_contact = true;
                r.contact_points_m.push(c.point_m);
            }
        }
    }
    FrameState {
        time_s: f.time_s,
        robots,
    }
}

/// A progress bar on stderr, only when stderr is a terminal.
fn progress_bar(frames: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(frames);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} frames  {per_sec}  eta {eta}")
            .expect("valid template"),
    );
    bar
}
