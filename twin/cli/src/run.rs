//! `twin run <scene>`: run a scene end to end.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;

use crate::{Failure, report};

#[derive(Args)]
pub struct RunArgs {
    /// The scene file.
    scene: PathBuf,
    /// Seed of the run's random draws (default: the scene's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder for the run's files (default: recordings/<scene name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
    /// A verification to accept for a scene that runs without barriers
    /// (default: the certificate `twin verify` stored for its content).
    #[arg(long)]
    verification: Option<PathBuf>,
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let scene = Scene::load(&args.scene).map_err(Failure::input)?;
    if !scene.safety.enabled {
        crate::verify::bypass_allowed(&scene, args.verification.as_deref())?;
    }
    let seed = args.seed.unwrap_or(scene.seed);
    let mut twin =
        Twin::new(&scene, &ControllerRegistry::builtin(), seed).map_err(Failure::input)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("recordings").join(&scene.name));
    std::fs::create_dir_all(&out).map_err(|e| {
        Failure::run(format!(
            "cannot create the output folder {}: {e}",
            out.display()
        ))
    })?;

    let bar = progress_bar(scene.steps());
    let summary = twin.run(|r| {
        if r.step % 64 == 0 {
            bar.set_position(r.step);
        }
    });
    bar.finish_and_clear();

    let json = serde_json::to_string_pretty(&summary).expect("summaries serialize");
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, &json)
        .map_err(|e| Failure::run(format!("cannot write {}: {e}", summary_path.display())))?;
    if args.json {
        println!("{json}");
    } else {
        print!("{}", report::text(&summary));
        println!("  files: {}", summary_path.display());
    }
    Ok(())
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
