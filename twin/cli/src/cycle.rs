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

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{Fleet as PhysicalFleet, StepRecord, Twin};
use twin_core::scene::Scene;
use twin_maint::cycle::{Cycle, CycleFaults, CycleSettings};
use twin_maint::fleet::cycle_scene;
use twin_maint::single::{CycleReport, experiment_fleet};

use crate::Failure;
use crate::run::{Extra, RunArgs, recorder, report_run};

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
    let mut fleet = experiment_fleet(scene, &settings)
        .map_err(|e| Failure::input(format!("{}: {e}", scene.file.display())))?;
    let pads = fleet.pads().to_vec();
    let chosen: Vec<usize> = (0..scene.robots.len()).collect();

    let (physical, handle): (Option<Box<dyn PhysicalFleet>>, _) = match args.bridge.as_deref() {
        Some(path) => {
            let config = hwbridge::BridgeConfig::load(path).map_err(Failure::input)?;
            let boot = crate::bridge::physical(scene, &|r| {
                let i = scene.robot_index(r.id).unwrap_or(0);
                fleet.robots[i].pose
            })?;
            let bridge = crate::bridge::start(config, &pads, &boot)?;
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

    let out = crate::run::out_dir(args, &scene.name)?;
    // The recorder describes the cycle's world: the robots on their pads,
    // the pads, the scene's settings.
    let world = cycle_scene(scene, &fleet, &chosen, &[]);
    let probe = Twin::new(&world, &ControllerRegistry::builtin(), seed).map_err(Failure::input)?;
    let (mut recorder, files) = recorder(args, &world, &probe, seed, &out)?;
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
    cycle.run_experiment(controller.as_mut(), scene.steps(), &mut sink);
    let end = cycle.finish_with_twin(&mut fleet, &mut sink);
    if let Some(e) = record_error {
        return Err(Failure::run(e));
    }
    let summary = end.twin.summary();
    recorder.finish(&summary).map_err(Failure::run)?;

    let report = CycleReport::new(&end.outcome, &fleet);
    let cycle_path = out.join("cycle.json");
    std::fs::write(
        &cycle_path,
        serde_json::to_string_pretty(&report).expect("json"),
    )
    .map_err(|e| Failure::run(format!("cannot write {}: {e}", cycle_path.display())))?;
    let extra = Extra {
        file: cycle_path,
        line: report.line(scene.dt_s),
    };
    report_run(args, &out, &summary, files, handle.as_ref(), Some(extra))
}
