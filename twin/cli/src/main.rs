//! `twin`: the digital twin's command line.
//!
//! Thin: parses arguments and calls the subcommands in their own modules.

mod barrier;
mod bridge;
mod check;
mod cycle;
mod gap;
mod operate;
mod plot;
mod render;
mod replay;
mod report;
mod run;
mod scenes;
mod script;
mod serve;
mod slurm;
mod sweep;
mod track;
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A physics-based digital twin of the Robotarium swarm-robotics testbed.
#[derive(Parser)]
#[command(name = "twin", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and print a summary (steps, damage, safety, checks, timing).
    Run(run::RunArgs),
    /// Check a scene file without running it.
    Check(check::CheckArgs),
    /// List the bundled scenes.
    Scenes(scenes::ScenesArgs),
    /// One barrier-certificate filter call: a JSON object on stdin, one on
    /// stdout (see the README).
    Barrier,
    /// Gap coefficients alpha_1..3 from a run's MCAP log (the paper's least
    /// squares, and instrumental variables for closed-loop logs).
    Calibrate(gap::CalibrateArgs),
    /// The trajectory error E between two runs' MCAP logs (m).
    Gap(gap::GapArgs),
    /// Convert a run's MCAP log into a rerun recording (no simulation).
    Replay(replay::ReplayArgs),
    /// Render a run's MCAP log as an H.264 MP4 video and/or PNG frames
    /// (top view or the overhead camera's; no simulation).
    Render(render::RenderArgs),
    /// Monte Carlo verification: expected damage and safety, and whether the
    /// scene may run without online barriers.
    Verify(verify::VerifyArgs),
    /// Run or verify every point of a parameter grid of a scene: one table
    /// (CSV) and a plot (PNG) of the verdict metrics.
    Sweep(sweep::SweepArgs),
    /// Continuous operation in simulated time: an experiment back to back,
    /// robots charging in between, with faults; charge cycles, success rate,
    /// interventions, availability, battery traces.
    Operate(operate::OperateArgs),
    /// Track robots' ArUco markers in a video or camera (OpenCV).
    Track(track::TrackArgs),
    /// The remotely accessible testbed: an HTTP server and web page where
    /// users submit experiments that are verified, queued and run.
    Serve(serve::ServeArgs),
    /// Serve one Python script over an inherited socket (the `rps` package
    /// starts this when a script runs outside `twin run`).
    #[command(hide = true)]
    Link(script::LinkArgs),
}

/// An error for the user: printed once, with the exit code it deserves.
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    /// Bad input (scene, arguments, files): exit code 2.
    pub fn input(message: impl std::fmt::Display) -> Self {
        Self {
            code: 2,
            message: message.to_string(),
        }
    }

    /// Something failed while running: exit code 1.
    pub fn run(message: impl std::fmt::Display) -> Self {
        Self {
            code: 1,
            message: message.to_string(),
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Check(args) => check::check(&args),
        Command::Scenes(args) => scenes::scenes(&args),
        Command::Barrier => barrier::barrier(),
        Command::Replay(args) => replay::replay(&args),
        Command::Render(args) => render::render(&args),
        Command::Calibrate(args) => gap::calibrate(&args),
        Command::Gap(args) => gap::gap(&args),
        Command::Verify(args) => verify::verify(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Operate(args) => operate::operate_cmd(&args),
        Command::Track(args) => track::track(&args),
        Command::Serve(args) => serve::serve(&args),
        Command::Link(args) => script::link(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
