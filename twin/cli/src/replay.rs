//! `twin replay <log.mcap>`: a rerun recording from a run's log, without
//! simulating again (the same recording `twin run --rrd` makes).

use std::path::PathBuf;

use clap::Args;
use twin_record::LogReader;
use twin_rerun::Targets;

use crate::Failure;

#[derive(Args)]
pub struct ReplayArgs {
    /// The run's MCAP log (`<out>/run.mcap` of `twin run`).
    log: PathBuf,
    /// Save the recording to this `.rrd` file (default, when no viewer is
    /// asked for: the log's path with the extension `.rrd`).
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// Stream the recording to a rerun viewer spawned for it.
    #[arg(long)]
    spawn: bool,
    /// Stream the recording to a running rerun viewer.
    #[arg(long, value_name = "ADDR", num_args = 0..=1,
          default_missing_value = twin_rerun::DEFAULT_VIEWER)]
    connect: Option<String>,
}

pub fn replay(args: &ReplayArgs) -> Result<(), Failure> {
    let reader = LogReader::open(&args.log)
        .map_err(|e| Failure::input(format!("{}: {e}", args.log.display())))?;
    let mut targets = Targets {
        rrd: args.rrd.clone(),
        spawn: args.spawn,
        connect: args.connect.clone(),
    };
    if targets.is_empty() {
        targets.rrd = Some(args.log.with_extension("rrd"));
    }
    let stats = twin_rerun::replay(&reader, &targets).map_err(|e| match e {
        twin_rerun::RerunError::Read(e) => Failure::input(format!("{}: {e}", args.log.display())),
        e => Failure::run(e),
    })?;
    let info = reader.info();
    println!(
        "replayed {} of {} steps of {} (seed {}){}",
        stats.frames,
        info.steps,
        info.scene.name,
        info.seed,
        if stats.complete {
            ""
        } else {
            ": the log was cut short, replayed up to its last complete chunk"
        }
    );
    if let Some(rrd) = &targets.rrd {
        println!("  files: {}", rrd.display());
    }
    Ok(())
}
