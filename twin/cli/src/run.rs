//! `twin run <scene>`: run a scene end to end.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_record::LogOptions;
use twin_record::schema::RunInfo;
use twin_rerun::{RunRecorder, Targets};

use crate::{Failure, report};

#[derive(Args)]
pub struct RunArgs {
    /// The scene file (`.toml`), or an experiment script written against the
    /// testbed's Python API (`.py`).
    pub scene: PathBuf,
    /// Seed of the run's random draws (default: the scene's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder for the run's files (default: recordings/<scene name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// A verification to accept for a scene that runs without barriers
    /// (default: the certificate `twin verify` stored for its content).
    #[arg(long)]
    pub verification: Option<PathBuf>,
    /// Do not write the MCAP log (`<out>/run.mcap`).
    #[arg(long)]
    pub no_log: bool,
    /// Save a rerun recording of the run to this `.rrd` file.
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Stream the run live to a rerun viewer spawned for it.
    #[arg(long)]
    pub spawn: bool,
    /// Stream the run live to a running rerun viewer.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = twin_rerun::DEFAULT_VIEWER)]
    pub connect: Option<String>,
    /// Drive the scene's physical robots through this hwbridge config (a mixed
    /// experiment); a script's robots are physical as `--physical` says.
    #[arg(long, value_name = "FILE")]
    pub bridge: Option<PathBuf>,
    /// A script's robots (its ids, comma-separated) that the bridge drives; the
    /// rest are simulated (default with `--bridge`: all of them, as on the
    /// testbed). A scene says `kind = "physical"` instead.
    #[arg(long, value_name = "IDS", value_delimiter = ',', requires = "bridge")]
    pub physical: Option<Vec<u32>>,
    /// After the run, render its log as an H.264 MP4 video to this file
    /// (1280x720, 30 fps, top view; `twin render` for other options).
    #[arg(long, value_name = "FILE")]
    pub video: Option<PathBuf>,
    /// Run the experiment as one maintenance cycle, as the testbed does: the
    /// robots start on charging pads, drive to the initial conditions, run,
    /// return to free pads and dock, under the scene's barriers (the pads:
    /// the scene's `[[chargers]]`, one per robot, or the testbed's charger
    /// slots). Writes `<out>/cycle.json`. Scenes and scripts.
    #[arg(long)]
    pub cycle: bool,
    #[command(flatten)]
    pub script: crate::script::ScriptOptions,
    #[command(flatten)]
    pub slurm: crate::slurm::SlurmOptions,
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    if args.slurm.slurm {
        return crate::slurm::run(args, &args.slurm);
    }
    if args.video.is_some() && args.no_log {
        return Err(Failure::input(
            "--video renders the run's MCAP log, which --no-log turns off: drop one of them",
        ));
    }
    if crate::script::is_script(&args.scene) {
        return crate::script::run(args);
    }
    if args.physical.is_some() {
        return Err(Failure::input(format!(
            "--physical names a script's robots; the scene {} marks its own with kind = \"physical\"",
            args.scene.display()
        )));
    }
    let scene = Scene::load(&args.scene).map_err(Failure::input)?;
    if !scene.safety.enabled {
        crate::verify::bypass_allowed(&scene, args.verification.as_deref())?;
    }
    let seed = args.seed.unwrap_or(scene.seed);
    if args.cycle {
        return crate::cycle::run(args, &scene, seed);
    }
    let twin = Twin::new(&scene, &ControllerRegistry::builtin(), seed).map_err(Failure::input)?;
    let (mut twin, bridge) = crate::bridge::attach(twin, &scene, args.bridge.as_deref())?;
    let out = out_dir(args, &scene.name)?;

    let (mut recorder, files) = recorder(args, &scene, &twin, seed, &out)?;
    let bar = progress_bar(scene.steps());
    while !twin.is_finished() {
        let r = twin.step();
        if r.step % 64 == 0 {
            bar.set_position(r.step);
        }
        recorder.record(r).map_err(Failure::run)?;
    }
    bar.finish_and_clear();
    twin.finish();
    let summary = twin.summary();
    recorder.finish(&summary).map_err(Failure::run)?;
    report_run(args, &out, &summary, files, bridge.as_ref(), None)
}

/// The run's output folder, created: `--out`, or `recordings/<name>`.
pub(crate) fn out_dir(args: &RunArgs, name: &str) -> Result<PathBuf, Failure> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("recordings").join(name));
    std::fs::create_dir_all(&out).map_err(|e| {
        Failure::run(format!(
            "cannot create the output folder {}: {e}",
            out.display()
        ))
    })?;
    Ok(out)
}

/// Extra output of a run: its own file and a line for the report.
pub(crate) struct Extra {
    pub file: PathBuf,
    pub line: String,
}

/// The end of a run: writes `summary.json` (and the bridge's report),
/// renders the video if asked, prints the report (or the JSON summary)
/// with `files`; an error if the controller failed.
pub(crate) fn report_run(
    args: &RunArgs,
    out: &Path,
    summary: &twin_core::pipeline::RunSummary,
    mut files: Vec<PathBuf>,
    bridge: Option<&hwbridge::BridgeHandle>,
    extra: Option<Extra>,
) -> Result<(), Failure> {
    let json = serde_json::to_string_pretty(summary).expect("summaries serialize");
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, &json)
        .map_err(|e| Failure::run(format!("cannot write {}: {e}", summary_path.display())))?;
    let line = extra.map(|e| {
        files.insert(0, e.file);
        e.line
    });
    if let Some(e) = &summary.controller_error {
        return Err(Failure::run(format!(
            "{e}; the run stopped there ({} and the log end at that step)",
            summary_path.display()
        )));
    }
    files.extend(crate::bridge::write_report(bridge, out)?);
    let video = match &args.video {
        Some(path) => {
            let log = out.join("run.mcap");
            let job = crate::render::RenderJob::video(path.clone());
            Some(crate::render::render_log(&log, &job)?.text(&log))
        }
        None => None,
    };
    if args.json {
        println!("{json}");
        if let Some(line) = &line {
            eprint!("{line}");
        }
        if let Some(text) = &video {
            eprint!("{text}");
        }
    } else {
        print!("{}", report::text(summary));
        if let Some(line) = &line {
            print!("{line}");
        }
        files.insert(0, summary_path);
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        println!("  files: {}", files.join(", "));
        if let Some(text) = &video {
            print!("{text}");
        }
    }
    Ok(())
}

/// The run's recorders (the MCAP log unless `--no-log`, rerun if asked)
/// and the files they write.
pub(crate) fn recorder(
    args: &RunArgs,
    scene: &Scene,
    twin: &Twin,
    seed: u64,
    out: &Path,
) -> Result<(RunRecorder, Vec<PathBuf>), Failure> {
    let info = RunInfo::new(scene, twin.model(), seed);
    let mut recorder = RunRecorder::new(info);
    let mut files = Vec::new();
    if !args.no_log {
        let path = out.join("run.mcap");
        recorder = recorder
            .with_log(&path, scene, LogOptions::default())
            .map_err(Failure::run)?;
        files.push(path);
    }
    let targets = Targets {
        rrd: args.rrd.clone(),
        spawn: args.spawn,
        connect: args.connect.clone(),
    };
    recorder = recorder.with_rerun(&targets, scene).map_err(Failure::run)?;
    files.extend(args.rrd.clone());
    Ok((recorder, files))
}

/// A progress bar on stderr, only when stderr is a terminal.
fn progress_bar(steps: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(steps);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {bar:40} {pos}/{len} steps  {per_sec}  eta {eta}")
            .expect("valid template"),
    );
    bar
}
