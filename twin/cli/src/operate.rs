//! `twin operate <experiment> --robots N --hours H`: continuous operation
//! in simulated time (twin-maint): the experiment back to back, a new one
//! every cycle, the robots charging on their pads in between, with
//! injected faults; reports charge cycles, success rate, interventions,
//! availability and battery traces, and plots the states of charge.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use twin_core::RobotId;
use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;
use twin_maint::operate::{FaultRates, MAX_PADS, OperateReport, OperateSettings, operate};

use crate::Failure;

#[derive(Args)]
pub struct OperateArgs {
    /// The experiment: a scene (its robots and their initial conditions,
    /// its controller and settings). Its robots are drawn from the fleet
    /// each cycle.
    pub experiment: PathBuf,
    /// Robots of the fleet, each living on its own charger.
    #[arg(long, default_value_t = 3)]
    pub robots: usize,
    /// Simulated hours of operation.
    #[arg(long, default_value_t = 4.0)]
    pub hours: f64,
    /// Charging pads (default: one per robot; at most 20, the testbed's
    /// reachable charger slots).
    #[arg(long)]
    pub chargers: Option<usize>,
    /// Faults, as chances per robot and experiment: `freeze=P` (its software
    /// freezes during the experiment), `pad=P` (its pad fails as it docks),
    /// `miss=P` (it misses its pad on its first docking); comma-separated,
    /// e.g. `freeze=0.01,pad=0.005`.
    #[arg(long, value_name = "KIND=P,...", default_value = "")]
    pub faults: String,
    /// Minutes from one experiment's start to the next (the robots charge in
    /// what an experiment leaves of it).
    #[arg(long, default_value_t = 6.0)]
    pub cycle_min: f64,
    /// Seconds of experiment per cycle (default: the scene's duration).
    #[arg(long)]
    pub experiment_s: Option<f64>,
    /// Seed of the faults and the runs (default: the scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Output folder (default: recordings/<scene name>-operate):
    /// `operation.json`, `soc.csv`, `soc.png`, `operation.rrd`.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `freeze=P,pad=P,miss=P`.
fn parse_faults(text: &str) -> Result<FaultRates, Failure> {
    let mut f = FaultRates::default();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (key, value) = part.split_once('=').ok_or_else(|| {
            Failure::input(format!(
                "--faults: `{part}` is not KIND=P (e.g. freeze=0.01)"
            ))
        })?;
        let p: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|p: &f64| (0.0..=1.0).contains(p))
            .ok_or_else(|| {
                Failure::input(format!(
                    "--faults: {key}'s chance `{value}` is not a number in [0, 1]"
                ))
            })?;
        match key.trim() {
            "freeze" => f.freeze = p,
            "pad" => f.pad = p,
            "miss" => f.miss = p,
            other => {
                return Err(Failure::input(format!(
                    "--faults: unknown fault `{other}` (known: freeze, pad, miss)"
                )));
            }
        }
    }
    Ok(f)
}

pub fn operate_cmd(args: &OperateArgs) -> Result<(), Failure> {
    let scene = Scene::load(&args.experiment).map_err(Failure::input)?;
    if !(args.hours > 0.0 && args.hours.is_finite()) {
        return Err(Failure::input("--hours must be positive"));
    }
    if !(args.cycle_min > 0.0 && args.cycle_min.is_finite()) {
        return Err(Failure::input("--cycle-min must be positive"));
    }
    let chargers = args.chargers.unwrap_or(args.robots);
    if chargers > MAX_PADS {
        return Err(Failure::input(format!(
            "--chargers {chargers}: the arena has {MAX_PADS} reachable charger slots"
        )));
    }
    let experiment_s = args.experiment_s.unwrap_or(scene.duration_s);
    let settings = OperateSettings {
        robots: args.robots,
        chargers,
        duration_s: args.hours * 3600.0,
        experiment_s,
        cycle_s: args.cycle_min * 60.0,
        faults: parse_faults(&args.faults)?,
        seed: args.seed.unwrap_or(scene.seed),
        ..OperateSettings::default()
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("recordings").join(format!("{}-operate", scene.name)));
    std::fs::create_dir_all(&out).map_err(|e| {
        Failure::run(format!(
            "cannot create the output folder {}: {e}",
            out.display()
        ))
    })?;
    let registry = ControllerRegistry::builtin();
    // The controller's parameters are checked once, before hours of work.
    registry.build(&scene).map_err(Failure::input)?;
    let started = std::time::Instant::now();
    let report = operate(
        &scene,
        &mut |seed| Ok(registry.build_seeded(&scene, seed)?),
        &settings,
        &mut |_| {},
    )
    .map_err(|e| match e {
        twin_maint::operate::OperateError::Twin(e) => Failure::run(e),
        e => Failure::input(e),
    })?;
    let wall_s = started.elapsed().as_secs_f64();

    let json = serde_json::to_string_pretty(&report).expect("reports serialize");
    let write = |name: &str, bytes: &[u8]| {
        let p = out.join(name);
        std::fs::write(&p, bytes)
            .map_err(|e| Failure::run(format!("cannot write {}: {e}", p.display())))
            .map(|()| p)
    };
    let mut files = vec![write("operation.json", json.as_bytes())?];
    files.push(write("soc.csv", soc_csv(&report).as_bytes())?);
    let png = out.join("soc.png");
    crate::plot::soc(&png, &scene.name, &report)?;
    files.push(png);
    let rrd = out.join("operation.rrd");
    let ids: Vec<RobotId> = report.robots.iter().map(|r| r.id).collect();
    let events: Vec<(f64, String)> = report
        .interventions
        .iter()
        .map(|i| (i.at_s, intervention_text(i)))
        .collect();
    twin_rerun::save_operation(&rrd, &ids, &report.trace, &events).map_err(Failure::run)?;
    files.push(rrd);
    if args.json {
        println!("{json}");
    } else {
        print!("{}", text(&scene, &settings, &report, wall_s));
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        println!("  files: {}", files.join(", "));
    }
    Ok(())
}

fn intervention_text(i: &twin_maint::operate::Intervention) -> String {
    match i.robot {
        Some(r) => format!("robot {r}: {}", i.reason),
        None => format!("pad {}: {}", i.pad.unwrap_or(0), i.reason),
    }
}

/// The trace as CSV: `time_s`, then one column per robot.
fn soc_csv(r: &OperateReport) -> String {
    let mut s = String::from("time_s");
    for robot in &r.robots {
        let _ = write!(s, ",soc_robot_{}", robot.id);
    }
    s.push('\n');
    for (t, soc) in &r.trace {
        let _ = write!(s, "{t:.3}");
        for v in soc {
            let _ = write!(s, ",{v:.6}");
        }
        s.push('\n');
    }
    s
}

fn text(scene: &Scene, o: &OperateSettings, r: &OperateReport, wall_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "twin operate: {} ({} of {} robots per experiment), {:.2} h simulated in {wall_s:.1} s wall",
        scene.name,
        scene.robots.len(),
        o.robots,
        r.duration_s / 3600.0
    );
    let _ = writeln!(
        s,
        "  cycles {} (every {:.1} min, {:.0} s of experiment): {} experiments run, {} skipped (too few robots charged above {:.0} %)",
        r.cycles,
        o.cycle_s / 60.0,
        o.experiment_s,
        r.experiments,
        r.skipped,
        100.0 * r.required_soc
    );
    let _ = writeln!(
        s,
        "  faults per robot and experiment: freeze {}, pad {}, miss {}",
        o.faults.freeze, o.faults.pad, o.faults.miss
    );
    let _ = writeln!(
        s,
        "  success rate {:.1} %, availability {:.1} %, interventions {}, damage {:.4} J",
        100.0 * r.success_rate,
        100.0 * r.availability,
        r.interventions.len(),
        r.damage_j
    );
    let _ = writeln!(
        s,
        "\n  robot  experiments  charge cycles  failures  availability  lowest charge"
    );
    for robot in &r.robots {
        let _ = writeln!(
            s,
            "  {:>5}  {:>11}  {:>13}  {:>8}  {:>11.1}%  {:>12.1}%",
            robot.id,
            robot.experiments,
            robot.charge_cycles,
            robot.failures,
            100.0 * robot.availability,
            100.0 * robot.min_soc
        );
    }
    if !r.interventions.is_empty() {
        s += "\n  interventions:\n";
        for i in &r.interventions {
            let _ = writeln!(s, "  {:>8.1} min  {}", i.at_s / 60.0, intervention_text(i));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_parse_and_bad_ones_say_why() {
        let f = parse_faults("freeze=0.01, pad=0.5").unwrap();
        assert_eq!((f.freeze, f.pad, f.miss), (0.01, 0.5, 0.0));
        assert_eq!(parse_faults("").unwrap(), FaultRates::default());
        let e = parse_faults("freeze=2").unwrap_err().message;
        assert!(e.contains("freeze") && e.contains("[0, 1]"), "{e}");
        let e = parse_faults("melt=0.1").unwrap_err().message;
        assert!(e.contains("melt"), "{e}");
        let e = parse_faults("freeze").unwrap_err().message;
        assert!(e.contains("KIND=P"), "{e}");
    }
}
