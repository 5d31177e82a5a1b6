//! `twin calibrate <log.mcap>` and `twin gap <a.mcap> <b.mcap>`: the
//! simulation-to-hardware gap from the twin's MCAP logs.
//!
//! Calibration reads, per robot, the observed poses (what the camera
//! reported) and the commands the motors executed (`applied`: after the
//! safety filter and wheel clipping) and fits the paper's gap coefficients
//! by least squares ([`twin_core::gap::calibrate_tracks`]), the paper's
//! method, and by instrumental variables, which closed-loop data needs (the
//! scene snippet it prints uses those). A step leaves
//! a robot's track, which restarts after it, when the robot was lost (a
//! physical robot's stale pose) or in contact (pushed, so its motion is not
//! the model's). The trajectory error compares true poses (for a hardware
//! or mixed log, a physical robot's true pose is the tracked one).

use std::path::{Path, PathBuf};

use clap::Args;
use serde::Serialize;
use twin_core::RobotId;
use twin_core::gap::{Calibration, CalibrationSample, calibrate_tracks, trajectory_error_m};
use twin_record::LogReader;
use twin_record::schema::RunInfo;

use crate::Failure;

#[derive(Args)]
pub struct CalibrateArgs {
    /// A run's MCAP log (`<out>/run.mcap` of `twin run`, or a hardware run's).
    log: PathBuf,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct GapArgs {
    /// The reference run's MCAP log (e.g. the simulation).
    a: PathBuf,
    /// The other run's MCAP log (e.g. the same experiment on hardware).
    b: PathBuf,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
}

/// What [`each_frame`] read besides the frames.
struct Log {
    info: RunInfo,
    /// The log was cut short: read up to its last complete chunk.
    cut_short: bool,
}

/// Streams the log's frames (up to its last complete chunk) to `visit`, one
/// at a time, so a long log is never held in memory.
fn each_frame(
    path: &Path,
    mut visit: impl FnMut(&RunInfo, &twin_record::Frame<'_>),
) -> Result<Log, Failure> {
    let bad = |e: &dyn std::fmt::Display| Failure::input(format!("{}: {e}", path.display()));
    let reader = LogReader::open(path).map_err(|e| bad(&e))?;
    for f in reader.frames() {
        visit(reader.info(), &f.map_err(|e| bad(&e))?);
    }
    let cut_short = !reader.is_complete();
    Ok(Log {
        info: reader.info().clone(),
        cut_short,
    })
}

#[derive(Serialize)]
struct CalibrationReport<'a> {
    log: String,
    scene: &'a str,
    seed: u64,
    /// The gap coefficients the run was simulated with (for a simulated log).
    model_gap: [f64; 3],
    /// All robots' tracks in one regression.
    pooled: Calibration,
    robots: Vec<RobotCalibration>,
    /// Steps left out: robot lost, in contact.
    excluded_lost: u64,
    excluded_contact: u64,
    cut_short: bool,
}

#[derive(Serialize)]
struct RobotCalibration {
    id: RobotId,
    /// `None` when this robot's samples cannot determine the coefficients.
    calibration: Option<Calibration>,
    error: Option<String>,
}

pub fn calibrate(args: &CalibrateArgs) -> Result<(), Failure> {
    // tracks[i]: robot i's stretches of consecutive usable samples.
    let mut tracks: Vec<Vec<Vec<CalibrationSample>>> = Vec::new();
    let (mut lost, mut contact) = (0u64, 0u64);
    let log = each_frame(&args.log, |info, f| {
        if tracks.is_empty() {
            tracks = vec![vec![Vec::new()]; info.robots.len()];
        }
        for (i, robot_tracks) in tracks.iter_mut().enumerate() {
            let is_lost = f.lost.get(i).copied().unwrap_or(false);
            let in_contact = f.contacts.in_contact.get(i).copied().unwrap_or(false);
            let (Some(pose), Some(command)) = (f.observed_poses.get(i), f.commands.applied.get(i))
            else {
                continue;
            };
            let sample = CalibrationSample {
                time_s: f.time_s,
                pose: *pose,
                command: *command,
            };
            let track = robot_tracks.last_mut().expect("never empty");
            if is_lost || !sample.pose.iter().all(|v| v.is_finite()) {
                // A stale pose ends no pair: the track stops before it.
                lost += u64::from(is_lost);
                robot_tracks.push(Vec::new());
            } else if in_contact || !command.iter().all(|v| v.is_finite()) {
                // Pushed during this step: the pose still ends the previous
                // pair, but no pair starts here.
                contact += u64::from(in_contact);
                track.push(sample);
                robot_tracks.push(Vec::new());
            } else {
                track.push(sample);
            }
        }
    })?;
    let tracks: Vec<Vec<Vec<CalibrationSample>>> = tracks
        .into_iter()
        .map(|robot| robot.into_iter().filter(|t| t.len() >= 2).collect())
        .collect();
    let all: Vec<&[CalibrationSample]> = tracks.iter().flatten().map(Vec::as_slice).collect();
    let pooled = calibrate_tracks(&all)
        .map_err(|e| Failure::input(format!("{}: cannot calibrate: {e}", args.log.display())))?;
    let robots = log
        .info
        .robots
        .iter()
        .zip(&tracks)
        .map(|(r, t)| {
            let slices: Vec<&[CalibrationSample]> = t.iter().map(Vec::as_slice).collect();
            match calibrate_tracks(&slices) {
                Ok(c) => RobotCalibration {
                    id: r.id,
                    calibration: Some(c),
                    error: None,
                },
                Err(e) => RobotCalibration {
                    id: r.id,
                    calibration: None,
                    error: Some(e.to_string()),
                },
            }
        })
        .collect();
    let report = CalibrationReport {
        log: args.log.display().to_string(),
        scene: &log.info.scene.name,
        seed: log.info.seed,
        model_gap: log.info.model.gap,
        pooled,
        robots,
        excluded_lost: lost,
        excluded_contact: contact,
        cut_short: log.cut_short,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("reports serialize")
        );
    } else {
        print!("{}", calibration_text(&report));
    }
    Ok(())
}

fn calibration_text(r: &CalibrationReport<'_>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let p = &r.pooled;
    let _ = writeln!(
        s,
        "calibration of {} ({}, seed {}): {} rate samples{}",
        r.log,
        r.scene,
        r.seed,
        p.samples,
        if r.cut_short {
            " (the log was cut short: read up to its last complete chunk)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        s,
        "  model: x' = a1 v cos(theta), y' = a2 v sin(theta), theta' = a3 omega (observed poses, executed commands)"
    );
    let row = |s: &mut String, name: &str, c: &Calibration| {
        let _ = writeln!(
            s,
            "  {:<8} {:>10.4} {:>10.4} {:>10.4}   least squares (the paper's): residual rms {:.4} {:.4} {:.4}, std error {:.4} {:.4} {:.4}, {} samples",
            name,
            c.alpha[0],
            c.alpha[1],
            c.alpha[2],
            c.residual_rms[0],
            c.residual_rms[1],
            c.residual_rms[2],
            c.alpha_std_error[0],
            c.alpha_std_error[1],
            c.alpha_std_error[2],
            c.samples
        );
        if let (Some(a), Some(e)) = (c.alpha_iv, c.alpha_iv_std_error) {
            let _ = writeln!(
                s,
                "  {:<8} {:>10.4} {:>10.4} {:>10.4}   instrumental variables (closed-loop consistent): std error {:.4} {:.4} {:.4}, {} samples",
                "", a[0], a[1], a[2], e[0], e[1], e[2], c.iv_samples
            );
        }
    };
    let _ = writeln!(
        s,
        "  {:<8} {:>10} {:>10} {:>10}",
        "", "alpha_1", "alpha_2", "alpha_3"
    );
    row(&mut s, "all", p);
    if r.robots.len() > 1 {
        for robot in &r.robots {
            match (&robot.calibration, &robot.error) {
                (Some(c), _) => row(&mut s, &format!("robot {}", robot.id), c),
                (None, Some(e)) => {
                    let _ = writeln!(s, "  robot {}: {e}", robot.id);
                }
                _ => {}
            }
        }
    }
    if r.excluded_lost + r.excluded_contact > 0 {
        let _ = writeln!(
            s,
            "  left out: {} robot-steps lost, {} in contact",
            r.excluded_lost, r.excluded_contact
        );
    }
    let _ = writeln!(
        s,
        "  the log was simulated with gap = [{}, {}, {}]",
        r.model_gap[0], r.model_gap[1], r.model_gap[2]
    );
    let (best, how) = match p.alpha_iv {
        Some(a) => (a, "instrumental variables"),
        None => (p.alpha, "least squares"),
    };
    let _ = writeln!(s, "# for a scene file ({how}):");
    let _ = writeln!(s, "[model]");
    let _ = writeln!(s, "gap = [{:.4}, {:.4}, {:.4}]", best[0], best[1], best[2]);
    s
}

#[derive(Serialize)]
struct GapReport {
    a: String,
    b: String,
    /// Per robot (scene order): `E` of b's path against a's (m).
    robots: Vec<RobotGap>,
    /// Mean of the robots' `E` (m).
    mean_m: f64,
    cut_short: bool,
}

#[derive(Serialize)]
struct RobotGap {
    id: RobotId,
    error_m: f64,
}

/// Each robot's true positions, in order.
type Paths = Vec<Vec<[f64; 2]>>;

pub fn gap(args: &GapArgs) -> Result<(), Failure> {
    // Each robot's true path (finite positions only), in one pass per log.
    let paths = |path: &Path| -> Result<(Log, Paths), Failure> {
        let mut paths: Paths = Vec::new();
        let log = each_frame(path, |info, f| {
            paths.resize_with(info.robots.len(), Vec::new);
            for (path, p) in paths.iter_mut().zip(&f.true_poses) {
                if p[0].is_finite() && p[1].is_finite() {
                    path.push([p[0], p[1]]);
                }
            }
        })?;
        paths.resize_with(log.info.robots.len(), Vec::new);
        Ok((log, paths))
    };
    let (a, paths_a) = paths(&args.a)?;
    let (b, paths_b) = paths(&args.b)?;
    let ids = |l: &Log| l.info.robots.iter().map(|r| r.id).collect::<Vec<_>>();
    if ids(&a) != ids(&b) {
        return Err(Failure::input(format!(
            "{} and {} are not runs of the same robots: ids {:?} vs {:?}",
            args.a.display(),
            args.b.display(),
            ids(&a),
            ids(&b)
        )));
    }
    let mut robots = Vec::new();
    for (i, r) in a.info.robots.iter().enumerate() {
        let error_m = trajectory_error_m(&paths_a[i], &paths_b[i]).ok_or_else(|| {
            Failure::input(format!("robot {} has no poses in one of the logs", r.id))
        })?;
        robots.push(RobotGap { id: r.id, error_m });
    }
    let mean_m = robots.iter().map(|r| r.error_m).sum::<f64>() / robots.len().max(1) as f64;
    let report = GapReport {
        a: args.a.display().to_string(),
        b: args.b.display().to_string(),
        robots,
        mean_m,
        cut_short: a.cut_short || b.cut_short,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("reports serialize")
        );
    } else {
        println!(
            "trajectory error E of {} against {} (m): mean {:.6}",
            report.b, report.a, report.mean_m
        );
        for r in &report.robots {
            println!("  robot {:>3}: {:.6}", r.id, r.error_m);
        }
        if report.cut_short {
            println!("  (a log was cut short: compared up to its last complete chunk)");
        }
    }
    Ok(())
}
