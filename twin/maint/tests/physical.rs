//! The maintenance cycle with physical robots (issue 15, item 5): emulated
//! GRITSBots (`gritsbot-emu`, whose firmware charges on the arena's pads
//! and reports "charging" / "charged" / "charging failed") behind a real
//! bridge over loopback, tracked by the emulator's ground-truth feed. The
//! cycle is the one virtual robots run: drive-in from the pads, the
//! experiment, the return and docking under the barriers. Here the docking
//! is judged by what the robots report (status messages and heartbeats
//! through the bridge), and checked against the emulator's ground truth.
//!
//! Everything runs in real time: the bridge paces each cycle's twin.

use std::collections::BTreeMap;
use std::time::Duration;

use hwbridge::config::{EmulatedPad, EmulatorSettings};
use hwbridge::{Bridge, BridgeConfig, BridgeHandle, Condition, EventKind, PoseSettings};
use twin_core::RobotId;
use twin_core::battery::ChargerState;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{Fleet as PhysicalFleet, StepRecord};
use twin_core::scene::{Charger, RobotKind, Scene};
use twin_maint::cycle::{CycleFaults, CycleOutcome, CycleSettings, RobotOutcome, run_cycle};
use twin_maint::fleet::{Fleet, OutReason, Service};
use twin_maint::operate::{pad_inset_m, pads};
use twin_maint::select::{EnergyBudget, choose};

/// State of charge the emulated robots boot with.
const INITIAL_SOC: f64 = 0.6;

/// A short experiment next to the pads: robot `j` starts 0.35 m in front
/// of pad `j` (the pads of [`pads`] for 4 robots) and drives a slow arc for
/// 4 s under the barriers.
fn experiment() -> Scene {
    let text = r#"
name = "physical_cycle"
duration_s = 4.0
seed = 5
[safety]
enabled = true
safety_distance_m = 0.15
[[robots]]
id = 0
kind = "physical"
pose = [-1.208, -0.56, 1.5708]
[[robots]]
id = 1
kind = "physical"
pose = [-1.208, 0.56, -1.5708]
[[robots]]
id = 2
kind = "physical"
pose = [-0.906, -0.56, 1.5708]
[controller.constant]
commands = [[0.04, 0.3], [0.04, -0.3], [0.04, 0.3]]
"#;
    Scene::parse(text, "physical_cycle.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// Short limits, as real time is spent waiting: the drive-in is over in
/// 12 s (each robot drives about 0.35 m), a docking round in 60 s; the
/// settle covers a heartbeat period, so the charger's word has arrived.
fn settings() -> CycleSettings {
    CycleSettings {
        drive_in_limit_s: 12.0,
        dock_limit_s: 60.0,
        settle_s: 1.5,
        ..CycleSettings::default()
    }
}

/// The tests run one at a time: each paces a twin, a bridge and 3 or 4
/// emulated robots in real time, and two of them at once on a loaded
/// 2-core machine make every loop late.
static REAL_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    REAL_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The fleet of `n` physical robots on the experiment's pads, and a bridge
/// to as many emulated robots booted on those pads, charging there.
fn fleet_and_bridge(n: usize, seed: u64) -> (Fleet, Bridge, Vec<Charger>) {
    let scene = experiment();
    let pads = pads(scene.arena.boundary, n, pad_inset_m(&scene));
    let fleet = Fleet::on_pads(
        n,
        pads.clone(),
        &scene.model,
        INITIAL_SOC,
        RobotKind::Physical,
    );
    let config = BridgeConfig {
        listen: "127.0.0.1:0".parse().unwrap(),
        pose: PoseSettings::Tracker {
            listen: "127.0.0.1:0".parse().unwrap(),
        },
        emulator: Some(EmulatorSettings {
            seed,
            initial_soc: INITIAL_SOC,
            chargers: pads
                .iter()
                .map(|p| EmulatedPad {
                    position: p.position,
                    radius_m: p.tolerance_m,
                    faulty: p.faulty,
                })
                .collect(),
            ..EmulatorSettings::default()
        }),
        ..BridgeConfig::default()
    };
    let robots: Vec<(u32, [f64; 3])> = fleet.robots.iter().map(|r| (r.id.get(), r.pose)).collect();
    let bridge = Bridge::start_emulated(&config, &robots).unwrap();
    (fleet, bridge, pads)
}

/// The robots the cycle takes: the three with the most charge among those
/// in service and charged enough (the cycle's energy bound).
fn pick(fleet: &Fleet, scene: &Scene) -> Vec<usize> {
    let candidates: Vec<(usize, f64)> = (0..fleet.robots.len())
        .filter(|&i| fleet.in_service(i))
        .map(|i| (i, fleet.soc(i)))
        .collect();
    let s = settings();
    let budget = EnergyBudget::new(
        &fleet.batteries,
        scene.model.max_speed_mps,
        s.drive_in_limit_s + scene.duration_s + s.dock_limit_s,
        0.1,
    );
    choose(&candidates, scene.robots.len(), &budget).expect("three robots charged enough")
}

/// What the emulator's ground truth showed of each robot over a cycle.
#[derive(Debug, Default, Clone, Copy)]
struct Seen {
    /// It was off every pad, not charging, at some step.
    left_the_pad: bool,
}

/// One cycle of the experiment with the fleet's `chosen` robots through
/// `physical`; calls `at_step` with each step's record.
fn cycle(
    fleet: &mut Fleet,
    chosen: &[usize],
    physical: Box<dyn PhysicalFleet>,
    seed: u64,
    at_step: &mut dyn FnMut(&StepRecord),
) -> (CycleOutcome, Box<dyn PhysicalFleet>) {
    let scene = experiment();
    let controller = ControllerRegistry::builtin()
        .build_seeded(&scene, seed)
        .unwrap();
    let steps = (scene.duration_s / scene.dt_s).round() as u64;
    let (outcome, back) = run_cycle(
        fleet,
        &scene,
        controller,
        chosen,
        steps,
        &CycleFaults::default(),
        &settings(),
        seed,
        Some(physical),
        at_step,
    )
    .unwrap();
    (outcome, back.expect("the fleet comes back"))
}

/// Robot `id`'s "charging" status messages, as the bridge received them.
fn charging_words(handle: &BridgeHandle) -> BTreeMap<u32, usize> {
    let mut out = BTreeMap::new();
    for e in handle.events() {
        if let (Some(id), EventKind::Status { msg, .. }) = (e.robot, &e.kind)
            && msg == "charging"
        {
            *out.entry(id).or_default() += 1;
        }
    }
    out
}

/// Where the emulator really has robot `id`, and whether it charges.
fn truth(handle: &BridgeHandle, id: usize) -> ([f64; 2], bool) {
    let frame = handle.emulator().unwrap().truth();
    let t = frame.robots.iter().find(|r| r.id == id).unwrap();
    ([t.x_m, t.y_m], t.charging)
}

fn on_a_pad(pads: &[Charger], p: [f64; 2]) -> Option<usize> {
    pads.iter().position(|c| c.couples(p))
}

#[test]
fn emulated_robots_dock_and_charge_through_the_bridge_three_cycles_each() {
    let _one = one_at_a_time();
    let (mut fleet, bridge, pads) = fleet_and_bridge(3, 21);
    let handle = bridge.handle();
    bridge
        .wait_ready(Some(Duration::from_secs(10)))
        .unwrap_or_else(|e| panic!("{e}"));
    // Booted on their pads: each said "charging" once registered.
    let words_at_start = charging_words(&handle);
    let scene = experiment();
    let mut physical: Box<dyn PhysicalFleet> = Box::new(bridge);
    let mut damage_j = 0.0;
    let mut closest_m = f64::INFINITY;
    for c in 0..3u64 {
        let chosen = pick(&fleet, &scene);
        assert_eq!(chosen, vec![0, 1, 2], "cycle {c}");
        let mut seen = [Seen::default(); 3];
        let h = handle.clone();
        let (outcome, back) = cycle(&mut fleet, &chosen, physical, 100 + c, &mut |_r| {
            for (j, s) in seen.iter_mut().enumerate() {
                let (p, charging) = truth(&h, j);
                if !charging && on_a_pad(&pads, p).is_none() {
                    s.left_the_pad = true;
                }
            }
        });
        physical = back;
        eprintln!(
            "cycle {c}: drive-in {} steps (done {}), return {} steps, closest {:?} m, events {:?}",
            outcome.drive_in_steps,
            outcome.drive_in_done,
            outcome.return_steps,
            outcome.min_pair_distance_m,
            outcome.events
        );
        damage_j += outcome.damage_j;
        closest_m = closest_m.min(outcome.min_pair_distance_m.unwrap_or(f64::INFINITY));
        assert!(outcome.drive_in_done, "cycle {c}: {outcome:?}");
        for (j, r) in outcome.robots.iter().enumerate() {
            let RobotOutcome::Docked { pad } = r.outcome else {
                panic!("cycle {c}: robot {j} did not dock: {outcome:?}");
            };
            assert!(
                seen[j].left_the_pad,
                "cycle {c}: robot {j} never left its pad"
            );
            // Ground truth: on the pad it docked on, and charging.
            let (p, charging) = truth(&handle, j);
            assert_eq!(
                on_a_pad(&pads, p),
                Some(pad),
                "cycle {c}: robot {j} at {p:?}"
            );
            assert!(
                charging,
                "cycle {c}: robot {j} is on pad {pad} but not charging"
            );
            assert_eq!(fleet.robots[j].service, Service::OnPad { pad });
        }
        // What the twin keeps of their charge is what they last reported.
        let mut reported = vec![None; 3];
        physical.power(&mut reported);
        for (j, p) in reported.iter().enumerate() {
            let p = p.expect("every robot reports its battery");
            assert_eq!(p.charger, ChargerState::Charging, "cycle {c}: robot {j}");
            let soc = fleet.soc(j);
            assert!(
                (soc - p.state().soc).abs() < 0.01 && soc > 0.2 && soc < INITIAL_SOC + 0.02,
                "cycle {c}: robot {j} at {soc}, reported {:.3}",
                p.state().soc
            );
        }
    }
    // Each docking was a charge cycle the robot itself reported: one more
    // "charging" per robot and cycle than at boot.
    let words = charging_words(&handle);
    for id in 0..3u32 {
        let start = words_at_start.get(&id).copied().unwrap_or(0);
        let n = words.get(&id).copied().unwrap_or(0);
        assert!(
            n >= start + 3,
            "robot {id}: {n} \"charging\" (at start {start})"
        );
    }
    assert_eq!(damage_j, 0.0);
    assert!(closest_m >= 0.15 - 0.005, "closest pair {closest_m} m");
    // Stopped on their pads: the bridge's report says charging.
    let report = handle.report();
    for r in &report.robots {
        assert_eq!(r.link.charger, Some("charging"), "{r:?}");
        assert_eq!(r.link.registrations, 1, "nobody rebooted: {r:?}");
    }
    drop(physical);
}

#[test]
fn a_robot_whose_software_freezes_is_found_by_its_heartbeats_and_left_out() {
    let _one = one_at_a_time();
    let (mut fleet, bridge, _pads) = fleet_and_bridge(4, 22);
    let handle = bridge.handle();
    bridge
        .wait_ready(Some(Duration::from_secs(10)))
        .unwrap_or_else(|e| panic!("{e}"));
    let scene = experiment();
    let mut physical: Box<dyn PhysicalFleet> = Box::new(bridge);

    // Cycle 1: robot 1's software freezes 1 s into the experiment.
    let chosen = pick(&fleet, &scene);
    assert_eq!(chosen, vec![0, 1, 2]);
    let freeze_at_s = settings().drive_in_limit_s + 1.0;
    let h = handle.clone();
    let mut frozen = false;
    let (outcome, back) = cycle(&mut fleet, &chosen, physical, 7, &mut |r| {
        if !frozen && r.time_s >= freeze_at_s {
            assert!(h.emulator().unwrap().set_frozen(1, true));
            frozen = true;
        }
    });
    physical = back;
    eprintln!("cycle 1: {:?}", outcome.events);
    assert!(frozen);
    assert_eq!(
        outcome.robots[1].outcome,
        RobotOutcome::Out {
            reason: OutReason::Froze
        },
        "{outcome:?}"
    );
    let noticed = outcome
        .events
        .iter()
        .find(|e| e.robot == 1 && e.what.contains("no heartbeat"))
        .expect("the freeze was noticed");
    // Found by the heartbeat timeout (3 s), not before.
    assert!(
        noticed.at_s >= freeze_at_s + settings().heartbeat_timeout_s,
        "{noticed:?}"
    );
    assert!(noticed.at_s <= freeze_at_s + settings().heartbeat_timeout_s + 1.0);
    for j in [0, 2] {
        assert!(
            matches!(outcome.robots[j].outcome, RobotOutcome::Docked { .. }),
            "{outcome:?}"
        );
    }
    assert!(matches!(fleet.robots[1].service, Service::Out { .. }));
    let link_down = |id: u32| {
        handle
            .report()
            .robots
            .iter()
            .find(|r| r.id == id)
            .unwrap()
            .condition
            == Condition::LinkDown
    };
    assert!(link_down(1), "the bridge sees robot 1's link down");

    // Out of rotation: the next experiment takes robot 3 in its place.
    assert_eq!(pick(&fleet, &scene), vec![0, 2, 3]);

    // An operator power-cycles it: it boots, registers again and beats.
    let link = |id: u32| {
        handle
            .report()
            .robots
            .into_iter()
            .find(|r| r.id == id)
            .unwrap()
            .link
    };
    let beats_frozen = link(1).heartbeats;
    assert_eq!(link(1).registrations, 1);
    assert!(handle.emulator().unwrap().set_frozen(1, false));
    let t = std::time::Instant::now();
    while link(1).registrations < 2 || link(1).heartbeats <= beats_frozen {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "robot 1 never came back"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Its charger state is what it reports now (off any pad).
    let mut power = vec![None];
    let mut single: Box<dyn PhysicalFleet> = physical;
    single
        .attach(&[RobotId(1)])
        .unwrap_or_else(|e| panic!("{e}"));
    single.power(&mut power);
    let p = power[0].expect("robot 1 reports its battery again");
    assert_eq!(p.charger, ChargerState::Unplugged, "{p:?}");
}
