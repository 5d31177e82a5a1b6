//! `twin track <source> --calib <file> [--out poses.mcap] [--json]`: tracks the robots in a
//! video file or a live camera with the overhead-camera pipeline (`twin-track`) and logs
//! their poses.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use twin_track::{
    ArenaStatus, CameraCalibration, Dictionary, PoseLog, SourceSpec, Tracker, TrackerConfig,
    config::ASSUMED_GRITSBOT_TOP_M, open_source,
};

use crate::Failure;

/// Track the robots in a video file or a live camera (OpenCV ArUco) and log their poses.
#[derive(Args)]
pub struct TrackArgs {
    /// A video file (or an image sequence such as `frames/%04d.png`), or `device:N`
    /// (`/dev/videoN`) for a live camera.
    source: String,
    /// The camera calibration: OpenCV FileStorage with `camera_matrix` and
    /// `distortion_coefficients` (the testbed tracker's `camera_calib.yml`).
    #[arg(long)]
    calib: PathBuf,
    /// Also write every frame's poses to this MCAP file (channel `/track/poses`, JSON).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object per frame, the testbed tracker's `{id: {x, y, theta}}`.
    #[arg(long)]
    json: bool,
    /// Height of the robots' markers above the floor (m); corrects the parallax.
    #[arg(long, default_value_t = ASSUMED_GRITSBOT_TOP_M)]
    marker_height_m: f64,
    /// Side of the robots' markers (m).
    #[arg(long, default_value_t = twin_track::config::GRITSBOT_MARKER_SIDE_M)]
    marker_side_m: f64,
    /// ArUco dictionary of the robots' markers.
    #[arg(long, default_value = "DICT_4X4_50")]
    dictionary: String,
    /// ArUco dictionary of the reference markers (ids 47-50 at (-1,-1), (1,-1), (1,1), (-1,1) m).
    #[arg(long, default_value = "DICT_4X4_100")]
    reference_dictionary: String,
    /// The robots expected, comma-separated; those not seen are reported missing
    /// (default: every robot seen so far).
    #[arg(long, value_delimiter = ',')]
    robots: Vec<u32>,
    /// The rolling search's period: each frame follows the robots of the previous frame
    /// and searches one of N bands of the frame in turn, so a robot coming into view is
    /// found within N frames; 1 searches every frame in full.
    #[arg(long, default_value_t = 10)]
    full_search_every: u32,
    /// Stop after this many frames.
    #[arg(long)]
    max_frames: Option<u64>,
}

fn config(args: &TrackArgs) -> Result<TrackerConfig, Failure> {
    let dict = |s: &str| s.parse::<Dictionary>().map_err(Failure::input);
    let mut config = TrackerConfig::robotarium(args.marker_height_m);
    config.robot_dictionary = dict(&args.dictionary)?;
    config.reference_dictionary = dict(&args.reference_dictionary)?;
    config.marker_side_m = args.marker_side_m;
    config.full_search_every = args.full_search_every;
    if !args.robots.is_empty() {
        config = config.with_robot_ids(args.robots.iter().copied());
    }
    config.validate().map_err(Failure::input)?;
    Ok(config)
}

pub fn track(args: &TrackArgs) -> Result<(), Failure> {
    let calib = CameraCalibration::load(&args.calib).map_err(Failure::input)?;
    let mut tracker = Tracker::new(calib, config(args)?).map_err(Failure::input)?;
    let spec: SourceSpec = args.source.parse().map_err(Failure::input)?;
    let mut source = open_source(&spec).map_err(Failure::input)?;
    let mut log = match &args.out {
        Some(path) => Some(PoseLog::create(path, source.name()).map_err(Failure::input)?),
        None => None,
    };
    let mut stdout = std::io::stdout().lock();
    let started = Instant::now();
    let (mut frames, mut fitted, mut held, mut unknown, mut poses, mut track_s) =
        (0u64, 0u64, 0u64, 0u64, 0u64, 0.0f64);
    let mut missing_frames: std::collections::BTreeMap<u32, u64> = Default::default();
    while args.max_frames.is_none_or(|m| frames < m) {
        let Some(frame) = source.next_frame().map_err(Failure::run)? else {
            break;
        };
        let tracked = tracker.track(&frame).map_err(Failure::run)?;
        frames += 1;
        track_s += tracked.stage_time_s.total_s();
        poses += tracked.poses.len() as u64;
        match tracked.arena {
            ArenaStatus::Fitted { .. } => fitted += 1,
            ArenaStatus::Held { .. } => held += 1,
            ArenaStatus::Unknown => unknown += 1,
        }
        for id in &tracked.missing {
            *missing_frames.entry(*id).or_default() += 1;
        }
        if let Some(log) = &mut log {
            log.write(&tracked).map_err(Failure::run)?;
        }
        if args.json {
            writeln!(stdout, "{}", tracked.to_tracker_json()).map_err(Failure::run)?;
        }
    }
    if let Some(log) = log {
        log.finish().map_err(Failure::run)?;
    }
    if !args.json {
        let per_frame_ms = 1e3 * track_s / frames.max(1) as f64;
        println!("source: {}", source.name());
        println!(
            "frames: {frames} in {:.2} s (tracking {per_frame_ms:.2} ms/frame)",
            started.elapsed().as_secs_f64()
        );
        println!("arena frame: fitted {fitted}, held {held}, unknown {unknown}");
        println!(
            "poses: {poses} ({:.1} per frame)",
            poses as f64 / frames.max(1) as f64
        );
        if missing_frames.is_empty() {
            println!("missing: none");
        } else {
            let list: Vec<String> = missing_frames
                .iter()
                .map(|(id, n)| format!("{id} ({n} frames)"))
                .collect();
            println!("missing: {}", list.join(", "));
        }
        if let Some(path) = &args.out {
            println!("poses written to {}", path.display());
        }
    }
    Ok(())
}
