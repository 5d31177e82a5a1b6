//! The safety stage of `twin run` on the crossing crowd: N = 25, 100, 400
//! robots on a 0.3 m grid driving to their mirror positions
//! ([`CrossingCrowd`], the generator the barrier bench uses), both
//! profiles, both modes, the scene's `[safety]` defaults (unicycles
//! through the projection point, wheel limits), the whole pipeline (noise,
//! contacts, the gap).
//!
//! Each (profile, N, mode) is run once with the default solver; its safety
//! stage's wall time per step is reported (`run wall`: on a shared machine
//! it counts the time other processes held the core). Then the stage
//! `twin run` builds from the scene ([`SafetyStage::new`]) replays the
//! run's observed poses and nominal commands, one call per step, once per
//! solver, in this process: `solver = "clarabel"` (the baseline) and
//! `"active_set"`; these figures are this thread's CPU time per call.
//! `clarabel/this` is the CPU clarabel mean over the row's mean (on a
//! `run wall` row: over the wall-clock mean).
//!
//! `cargo bench -p twin-core --bench safety`; `TWIN_SAFETY_STEPS` sets the
//! steps per run (default 600, i.e. 20 s; 300 at N = 400, where the
//! clarabel baseline takes tens of ms per step), `TWIN_SAFETY_N` and
//! `TWIN_SAFETY_PROFILE` (`rps` | `paper`) run a part.

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{SafetyOut, SafetyStage, SafetyStatus, Twin};
use twin_core::scene::bench::{CrossingCrowd, CrowdScene};
use twin_core::scene::{BarrierSolver, Scene};

const SPACING_M: f64 = 0.3;

fn scene(crowd: &CrossingCrowd, profile: &str, mode: &str, solver: &str, steps: usize) -> Scene {
    CrowdScene {
        crowd,
        name: None,
        duration_s: steps as f64 / 30.0,
        seed: 17,
        safety: &format!("profile = \"{profile}\"\nmode = \"{mode}\"\nsolver = \"{solver}\""),
    }
    .scene("crowd.toml")
    .expect("bench scene")
}

/// The inputs of the safety stage, step by step.
struct Inputs {
    poses: Vec<Vec<[f64; 3]>>,
    nominal: Vec<Vec<[f64; 2]>>,
    /// The stage's wall time per step in the run (ms).
    wall_ms: Vec<f64>,
    /// Steps whose status was not `solved`.
    unsolved: usize,
}

fn record(scene: &Scene) -> Inputs {
    let mut twin = Twin::new(scene, &ControllerRegistry::builtin(), 17).expect("bench twin");
    let mut rec = Inputs {
        poses: Vec::new(),
        nominal: Vec::new(),
        wall_ms: Vec::new(),
        unsolved: 0,
    };
    twin.run(|r| {
        rec.poses.push(r.observed_poses.clone());
        rec.nominal.push(r.nominal.clone());
        rec.wall_ms.push(r.stage_time_s.safety * 1e3);
        rec.unsolved += usize::from(r.safety_status != SafetyStatus::Solved);
    });
    rec
}

/// CPU time of this thread (s).
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "thread CPU clock");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The scene's safety stage with `solver` over the recorded inputs: CPU ms per call.
fn replay(scene: &Scene, solver: BarrierSolver, rec: &Inputs) -> Vec<f64> {
    let mut scene = scene.clone();
    scene.safety.solver = solver;
    let mut stage = SafetyStage::new(&scene, &scene.model).expect("bench safety settings");
    let n = scene.robots.len();
    let (mut safe, mut active) = (Vec::new(), Vec::new());
    let (mut modified, mut deviation, mut braked) = (vec![false; n], vec![0.0; n], vec![false; n]);
    rec.poses
        .iter()
        .zip(&rec.nominal)
        .map(|(p, u)| {
            let t = thread_cpu_s();
            stage.filter(
                p,
                u,
                SafetyOut {
                    safe: &mut safe,
                    modified: &mut modified,
                    deviation_mps: &mut deviation,
                    braked: &mut braked,
                    active: &mut active,
                },
            );
            (thread_cpu_s() - t) * 1e3
        })
        .collect()
}

/// Mean, p50, p99, worst.
fn stats(ms: &[f64]) -> [f64; 4] {
    let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
    let mut sorted = ms.to_vec();
    sorted.sort_by(f64::total_cmp);
    let pct = |p: f64| sorted[((sorted.len() - 1) as f64 * p).round() as usize];
    [mean, pct(0.5), pct(0.99), *sorted.last().unwrap()]
}

fn main() {
    let env = |k: &str| std::env::var(k).ok();
    let steps_env: Option<usize> = env("TWIN_SAFETY_STEPS").and_then(|v| v.parse().ok());
    let only_n: Option<usize> = env("TWIN_SAFETY_N").and_then(|v| v.parse().ok());
    let only_profile = env("TWIN_SAFETY_PROFILE");
    println!(
        "Crossing crowd in twin run ({SPACING_M} m grid, goals mirrored, [safety] defaults): safety stage ms per step over the whole run"
    );
    println!(
        "| profile | N   | steps | mode          | timing              | mean ms | p50 ms | p99 ms | worst ms | clarabel/this (mean) |"
    );
    println!(
        "|---------|-----|-------|---------------|---------------------|---------|--------|--------|----------|----------------------|"
    );
    for profile in ["rps", "paper"] {
        if only_profile.as_deref().is_some_and(|p| p != profile) {
            continue;
        }
        for n in [25usize, 100, 400] {
            if only_n.is_some_and(|m| m != n) {
                continue;
            }
            let crowd = CrossingCrowd::new(n, SPACING_M, 1.0);
            let steps = steps_env.unwrap_or(if n >= 400 { 300 } else { 600 });
            for mode in ["centralized", "decentralized"] {
                let s = scene(&crowd, profile, mode, "active_set", steps);
                let rec = record(&s);
                let base = stats(&replay(&s, BarrierSolver::Clarabel, &rec));
                let new = stats(&replay(&s, BarrierSolver::ActiveSet, &rec));
                let wall = stats(&rec.wall_ms);
                let k = rec.poses.len();
                for (name, t) in [
                    (format!("run wall ({} unsolved)", rec.unsolved), wall),
                    ("CPU clarabel".to_string(), base),
                    ("CPU active set".to_string(), new),
                ] {
                    println!(
                        "| {profile:7} | {n:3} | {k:5} | {mode:13} | {name:19} | {:7.3} | {:6.3} | {:6.3} | {:8.3} | {:19.1}x |",
                        t[0],
                        t[1],
                        t[2],
                        t[3],
                        base[0] / t[0],
                    );
                }
            }
        }
    }
    println!(
        "\ntargets: centralized N = 100 <= 1 ms per step (both profiles), N = 400 <= 5 ms; decentralized N = 400 <= 1 ms\n(decentralized: one planar QP per robot; the solver setting does not apply there)"
    );
}
