//! `twin run <scene> --cycle`: the experiment as one maintenance cycle, as
//! the testbed runs a submission: its robots start on their charging pads,
//! drive to the scene's initial conditions, run the experiment, return to
//! free pads and dock, all in one twin under the scene's barriers
//! (twin-maint's [`Cycle`]). With `--bridge`, the physical robots do the
//! same through hwbridge, judged by what they report.
//!
//! The pads are the scene's `[[chargers]]` when it has one per robot, else
//! the testbed's charger slots (set in from the walls as `twin operate`
//! sets them). Files: those of `twin run` (the summary and log cover the
//! whole cycle; the end-of-run checks count the experiment's steps only),
//! and `<out>/cycle.json`: each robot's docking, the cycle's events.

use std::path::PathBuf;

use twin_core::battery::Cell;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{Fleet as PhysicalFleet, StepRecord, Twin};
use twin_core::scene::{Charger, RobotKind, Scene};
use twin_maint::cycle::{Cycle, CycleFaults, CycleSettings, RobotOutcome};
use twin_maint::fleet::{Fleet, cycle_scene};
use twin_maint::operate::{MAX_PADS, OperateSettings, pad_inset_m, pads};
use twin_maint::select::EnergyBudget;

use crate::run::{RunArgs, recorder};
use crate::{Failure, report};

/// The pads a cycle of `scene` uses.
fn cycle_pads(scene: &Scene) -> Result<Vec<Charger>, Failure> {
    let n = scene.robots.len();
    if scene.chargers.len() >= n {
        return Ok(scene.chargers.clone());
    }
    if n > MAX_PADS {
        return Err(Failure::input(format!(
            "{}: --cycle docks each robot on a pad: {n} robots need {n} [[chargers]] (the scene has {}; the testbed's reachable slots are {MAX_PADS})",
            scene.file.display(),
            scene.chargers.len()
        )));
    }
    Ok(pads(scene.arena.boundary, n, pad_inset_m(scene)))
}

/// The scene's robots on the pads, with their ids, kinds and charges.
fn fleet(scene: &Scene, pads: Vec<Charger>) -> Fleet {
    let n = scene.robots.len();
    let mut fleet = Fleet::on_pads(n, pads, &scene.model, 1.0, RobotKind::Virtual);
    for (i, r) in scene.robots.iter().enumerate() {
        fleet.robots[i].id = r.id;
        fleet.robots[i].kind = r.kind;
        fleet.batteries.set_cell(i, Cell::new(r.soc));
    }
    fleet
}

/// Refuses robots too low for the whole cycle at top speed and the reserve
/// (the robots the testbed would not choose).
fn check_charge(scene: &Scene, fleet: &Fleet, settings: &CycleSettings) -> Result<(), Failure> {
    let budget = EnergyBudget::new(
        &fleet.batteries,
        scene.model.max_speed_mps,
        settings.drive_in_limit_s + scene.duration_s + settings.dock_limit_s,
        OperateSettings::default().reserve_soc,
    );
    let low: Vec<String> = (0..fleet.robots.len())
        .filter(|&i| !budget.allows(fleet.soc(i)))
        .map(|i| {
            format!(
                "robot {} ({:.0} %)",
                fleet.robots[i].id,
                100.0 * fleet.soc(i)
            )
        })
        .collect();
    if low.is_empty() {
        return Ok(());
    }
    Err(Failure::input(format!(
        "{}: too low to drive a whole cycle (it needs {:.0} % charge): {}",
        scene.file.display(),
        100.0 * budget.required_soc(),
        low.join(", ")
    )))
}

/// Runs `scene` as one maintenance cycle.
pub fn run(args: &RunArgs, scene: &Scene, seed: u64) -> Result<(), Failure> {
    if args.spawn || args.connect.is_some() {
        return Err(Failure::input(
            "--cycle records to files: use --rrd instead of --spawn or --connect",
        ));
    }
    let settings = CycleSettings {
        start_on_arrival: true,
        ..CycleSettings::default()
    };
    let pads = cycle_pads(scene)?;
    let mut fleet = fleet(scene, pads.clone());
    check_charge(scene, &fleet, &settings)?;
    let chosen: Vec<usize> = (0..scene.robots.len()).collect();

    let (physical, handle): (Option<Box<dyn PhysicalFleet>>, _) = match args.bridge.as_deref() {
        Some(path) => {
            let boot = crate::bridge::physical(scene, &|r| {
                let i = scene.robots.iter().position(|s| s.id == r.id).unwrap_or(0);
                fleet.robots[i].pose
            })?;
            let bridge = crate::bridge::start(path, &pads, &boot)?;
            eprintln!(
                "bridge: listening on {}, {} physical robot(s) on their pads",
                bridge.local_addr(),
                boot.len()
            );
            let handle = bridge.handle();
            (Some(Box::new(bridge)), Some(handle))
        }
        None => (None, None),
    };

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
    // The recorder describes the cycle's world: the robots on their pads,
    // the pads, the scene's settings.
    let world = cycle_scene(scene, &fleet, &chosen, &[]);
    let probe = Twin::new(&world, &ControllerRegistry::builtin(), seed).map_err(Failure::input)?;
    let (mut recorder, mut files) = recorder(args, &world, &probe, seed, &out)?;
    drop(probe);

    let mut controller = ControllerRegistry::builtin()
        .build_seeded(scene, seed)
        .map_err(Failure::input)?;
    let mut record_error: Option<String> = None;
    let mut sink = |r: &StepRecord| {
        if record_error.is_none()
            && let Err(e) = recorder.record(r)
        {
            record_error = Some(e.to_string());
        }
    };
    let mut cycle = Cycle::begin(
        &fleet,
        scene,
        &chosen,
        &CycleFaults::default(),
        &settings,
        seed,
        physical,
        &mut sink,
    )
    .map_err(Failure::run)?;
    cycle.run_experiment(controller.as_mut(), scene.steps());
    let end = cycle.finish_with_twin(&mut fleet);
    if let Some(e) = record_error {
        return Err(Failure::run(e));
    }
    let summary = end.twin.summary();
    recorder.finish(&summary).map_err(Failure::run)?;

    let json = serde_json::to_string_pretty(&summary).expect("summaries serialize");
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, &json)
        .map_err(|e| Failure::run(format!("cannot write {}: {e}", summary_path.display())))?;
    let cycle_path = out.join("cycle.json");
    let cycle_json = serde_json::json!({
        "pads": pads.iter().map(|p| p.position).collect::<Vec<_>>(),
        "robots": end.outcome.robots.iter().map(|r| serde_json::json!({
            "id": fleet.robots[r.robot].id,
            "kind": fleet.robots[r.robot].kind,
            "outcome": r.outcome,
            "dock_rounds": r.dock_rounds,
        })).collect::<Vec<_>>(),
        "drive_in_steps": end.outcome.drive_in_steps,
        "drive_in_done": end.outcome.drive_in_done,
        "experiment_steps": end.outcome.experiment_steps,
        "return_steps": end.outcome.return_steps,
        "events": end.outcome.events,
    });
    std::fs::write(
        &cycle_path,
        serde_json::to_string_pretty(&cycle_json).expect("json"),
    )
    .map_err(|e| Failure::run(format!("cannot write {}: {e}", cycle_path.display())))?;
    files.insert(0, cycle_path);
    if let Some(e) = &summary.controller_error {
        return Err(Failure::run(format!(
            "{e}; the run stopped there ({} and the log end at that step)",
            summary_path.display()
        )));
    }
    files.extend(crate::bridge::write_report(handle.as_ref(), &out)?);
    let video = match &args.video {
        Some(path) => {
            let log = out.join("run.mcap");
            let job = crate::render::RenderJob::video(path.clone());
            Some(crate::render::render_log(&log, &job)?.text(&log))
        }
        None => None,
    };
    let docked = end
        .outcome
        .robots
        .iter()
        .filter(|r| matches!(r.outcome, RobotOutcome::Docked { .. }))
        .count();
    let line = format!(
        "  cycle: drive-in {} ({:.1} s), experiment {:.1} s, return {:.1} s; {docked}/{} robots docked and charging\n",
        if end.outcome.drive_in_done {
            "done"
        } else {
            "not done"
        },
        end.outcome.drive_in_steps as f64 * scene.dt_s,
        end.outcome.experiment_steps as f64 * scene.dt_s,
        end.outcome.return_steps as f64 * scene.dt_s,
        end.outcome.robots.len()
    );
    if args.json {
        println!("{json}");
        eprint!("{line}");
        if let Some(text) = &video {
            eprint!("{text}");
        }
    } else {
        print!("{}", report::text(&summary));
        print!("{line}");
        files.insert(0, summary_path);
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        println!("  files: {}", files.join(", "));
        if let Some(text) = &video {
            print!("{text}");
        }
    }
    Ok(())
}
