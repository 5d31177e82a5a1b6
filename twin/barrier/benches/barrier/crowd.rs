//! The crossing crowd: N = 25, 100, 400 robots on a 0.3 m grid
//! ([`CrossingCrowd`]), each driving to its mirror position through the
//! centre, so every pair meets; both profiles.
//!
//! The run is the twin's without contacts: the `go_to` controller (CLF,
//! gains 0.8 and 3, 0.2 m/s, scaled to the wheel limits, stop within 1 cm),
//! the filter as `twin run` configures it ([`TwinRobot::filter_config`]:
//! unicycles through the projection point, wheel limits, gap compensation,
//! step map, relaxation, state resolution), the twin's kinematics (the
//! robot's gap on the rates, an Euler step of the axle and an exact
//! rotation) and its default noise (camera 2 mm / 0.01 rad, velocity 3 %,
//! gap 2 % per run). It is recorded once, until every robot is within 1 cm
//! of its goal or `TWIN_BARRIER_CROWD_S` (default 20 s + N / 10 s, 20 s
//! from N = 400 on: 600 steps) has
//! passed; then every variant is timed on the recorded inputs, one filter
//! call per step as the twin makes them:
//!
//! - `clarabel`: the previous solver path (clarabel over a working set;
//!   planar singletons), the baseline;
//! - `active set`: the dual active-set method alone, clarabel as its
//!   fallback (`interior_point(false)`);
//! - `interior point`: the default, the interior-point method on clusters
//!   of 40 robots or more (finished, where its crossover does not settle,
//!   by the active-set method), the active set on the rest;
//! - `decentralized`: one planar QP per robot.
//!
//! The recording is made with `active set`, so the inputs are those of the
//! earlier tables. Interior-point columns: iterations and factorisations
//! of the normal matrix per step, hand-overs to the active-set method over
//! the run, and the per-step wall time of its parts (row loops,
//! factorisation with the symbolic analysis, triangular solves); `rows ms`
//! is the filter's rows stage.
//!
//! Per-call times are this thread's CPU time; with `repeats` passes, each
//! step keeps its fastest pass (the machine is shared), then the mean,
//! percentiles and worst are taken over the steps. `max |d cmd|` is the
//! largest difference from the clarabel variant's command over the run,
//! `sqrt(dv^2 + (d domega)^2)` in m/s.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_barrier::bench::{CrossingCrowd, TwinRobot};
use twin_barrier::{BarrierConfig, Mode, Profile, SafetyFilter};
use twin_control::unicycle::{clf_position, scale_to_wheel_limit};

use crate::{Only, thread_cpu_s};

const SPACING_M: f64 = 0.3;
const ROBOT: TwinRobot = TwinRobot::GRITSBOT_X;
const TOLERANCE_M: f64 = 0.01;

struct Recording {
    poses: Vec<Vec<[f64; 3]>>,
    commands: Vec<Vec<[f64; 2]>>,
    arrived: usize,
}

fn gaussian(rng: &mut ChaCha8Rng, std: f64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The centralized solver paths the bench compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solver {
    /// Clarabel over a working set (the baseline).
    Clarabel,
    /// The dual active-set method alone.
    ActiveSet,
    /// The interior-point method on large clusters, the active set on the rest (the default).
    Interior,
}

fn config(profile: Profile, mode: Mode, solver: Solver, crowd: &CrossingCrowd) -> BarrierConfig {
    ROBOT
        .filter_config(profile, mode, crowd.boundary)
        .active_set(solver != Solver::Clarabel)
        .interior_point(solver == Solver::Interior)
        .build()
        .expect("valid bench settings")
}

fn record(profile: Profile, crowd: &CrossingCrowd, duration_s: f64, seed: u64) -> Recording {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut filter =
        SafetyFilter::new(config(profile, Mode::Centralized, Solver::ActiveSet, crowd));
    let gap = ROBOT.gap.map(|g| g * (1.0 + gaussian(&mut rng, 0.02)));
    let mut poses = crowd.poses.clone();
    let mut rec = Recording {
        poses: Vec::new(),
        commands: Vec::new(),
        arrived: 0,
    };
    let steps = (duration_s / ROBOT.dt_s).round() as usize;
    for _ in 0..steps {
        let observed: Vec<[f64; 3]> = poses
            .iter()
            .map(|p| {
                [
                    p[0] + gaussian(&mut rng, 0.002),
                    p[1] + gaussian(&mut rng, 0.002),
                    p[2] + gaussian(&mut rng, 0.01),
                ]
            })
            .collect();
        let mut arrived = 0;
        let nominal: Vec<[f64; 2]> = observed
            .iter()
            .zip(&crowd.goals)
            .map(|(p, g)| {
                if (g[0] - p[0]).hypot(g[1] - p[1]) < TOLERANCE_M {
                    arrived += 1;
                    return [0.0, 0.0];
                }
                let [v, w] = clf_position(*p, *g, 0.8, 3.0);
                let v = v.clamp(-ROBOT.max_speed_mps, ROBOT.max_speed_mps);
                scale_to_wheel_limit(
                    [v, w],
                    ROBOT.wheel_radius_m,
                    ROBOT.base_length_m,
                    ROBOT.max_wheel_speed_radps,
                )
            })
            .collect();
        rec.arrived = arrived;
        if arrived == poses.len() {
            break;
        }
        let out = filter.filter(&observed, &nominal).expect("sizes match");
        for (p, u) in poses.iter_mut().zip(&out.commands) {
            let v = u[0] * (1.0 + gaussian(&mut rng, 0.03));
            let w = u[1] * (1.0 + gaussian(&mut rng, 0.03));
            let (s, c) = p[2].sin_cos();
            p[0] += ROBOT.dt_s * gap[0] * v * c;
            p[1] += ROBOT.dt_s * gap[1] * v * s;
            p[2] += ROBOT.dt_s * gap[2] * w;
        }
        rec.poses.push(observed);
        rec.commands.push(nominal);
    }
    rec
}

/// Per-step figures of one variant over a recording.
struct Timing {
    step_ms: Vec<f64>,
    commands: Vec<Vec<[f64; 2]>>,
    pivots: f64,
    changes: f64,
    factorizations: f64,
    fallbacks: u64,
    clarabel_calls: f64,
    rows_kept: f64,
    relaxed: u64,
    braked: u64,
    ipm_iterations: f64,
    ipm_factorizations: f64,
    ipm_handovers: u64,
    /// Per step (ms): rows stage, interior-point row loops, factorisation, solves.
    rows_ms: f64,
    ipm_rows_ms: f64,
    ipm_factor_ms: f64,
    ipm_solve_ms: f64,
}

fn time(cfg: &BarrierConfig, rec: &Recording, repeats: usize) -> Timing {
    let steps = rec.poses.len();
    let mut t = Timing {
        step_ms: vec![f64::INFINITY; steps],
        commands: Vec::with_capacity(steps),
        pivots: 0.0,
        changes: 0.0,
        factorizations: 0.0,
        fallbacks: 0,
        clarabel_calls: 0.0,
        rows_kept: 0.0,
        relaxed: 0,
        braked: 0,
        ipm_iterations: 0.0,
        ipm_factorizations: 0.0,
        ipm_handovers: 0,
        rows_ms: 0.0,
        ipm_rows_ms: 0.0,
        ipm_factor_ms: 0.0,
        ipm_solve_ms: 0.0,
    };
    for pass in 0..repeats {
        let mut filter = SafetyFilter::new(cfg.clone());
        for k in 0..steps {
            let start = thread_cpu_s();
            let out = filter
                .filter(&rec.poses[k], &rec.commands[k])
                .expect("sizes match");
            let ms = match (start, thread_cpu_s()) {
                (Some(a), Some(b)) => (b - a) * 1e3,
                _ => out.stats.timings.total_s * 1e3,
            };
            t.step_ms[k] = t.step_ms[k].min(ms);
            if pass == 0 {
                t.commands.push(out.commands.clone());
                t.pivots += out.stats.active_set_pivots as f64;
                t.changes += out.stats.active_set_changes as f64;
                t.factorizations += out.stats.active_set_factorizations as f64;
                t.clarabel_calls += out.stats.clarabel_solves as f64;
                t.rows_kept += out.stats.rows_kept as f64;
                t.ipm_iterations += out.stats.interior_point_iterations as f64;
                t.ipm_factorizations += out.stats.interior_point_factorizations as f64;
                t.ipm_handovers +=
                    (out.stats.interior_point_finishes + out.stats.interior_point_failures) as u64;
                let it = &out.stats.interior_point_timings;
                t.rows_ms += out.stats.timings.rows_s * 1e3;
                t.ipm_rows_ms += it.rows_s * 1e3;
                t.ipm_factor_ms += (it.factor_s + it.analyse_s) * 1e3;
                t.ipm_solve_ms += it.solve_s * 1e3;
            }
        }
        if pass == 0 {
            let c = filter.counters();
            t.fallbacks = c.active_set_fallbacks;
            t.relaxed = c.relaxed_problems;
            t.braked = c.braked_robot_steps;
        }
    }
    let s = steps.max(1) as f64;
    t.pivots /= s;
    t.changes /= s;
    t.factorizations /= s;
    t.clarabel_calls /= s;
    t.rows_kept /= s;
    t.ipm_iterations /= s;
    t.ipm_factorizations /= s;
    t.rows_ms /= s;
    t.ipm_rows_ms /= s;
    t.ipm_factor_ms /= s;
    t.ipm_solve_ms /= s;
    t
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k]
}

fn max_difference(profile: Profile, a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> f64 {
    let d = ROBOT.projection_distance_m(profile);
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y))
        .map(|(p, q)| (p[0] - q[0]).hypot(d * (p[1] - q[1])))
        .fold(0.0, f64::max)
}

pub fn run(only: &Only) {
    let duration = std::env::var("TWIN_BARRIER_CROWD_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok());
    for profile in [Profile::Rps, Profile::Paper] {
        if !only.profile(profile) {
            continue;
        }
        println!(
            "\nCrossing crowd, {profile:?} profile, twin settings: {SPACING_M} m grid, goals mirrored; CPU ms per step over the whole run, one thread"
        );
        println!(
            "| N   | steps | arrived | variant       | mean ms | p50 ms | p90 ms | p99 ms | worst ms | clarabel/this (mean) | kept rows | pivots/step | set changes/step | factorizations/step | ipm iterations/step | ipm factorizations/step | ipm handovers | fallbacks | clarabel calls/step | relaxed | braked | max abs d cmd (m/s) | rows ms | ipm rows ms | ipm factor ms | ipm solve ms |"
        );
        println!(
            "|-----|-------|---------|---------------|---------|--------|--------|--------|----------|----------------------|-----------|-------------|------------------|---------------------|---------------------|-------------------------|---------------|-----------|---------------------|---------|--------|---------------------|---------|-------------|---------------|--------------|"
        );
        for n in [25usize, 100, 400] {
            if !only.n(n) {
                continue;
            }
            let crowd = CrossingCrowd::new(n, SPACING_M, 1.0);
            let rec = record(
                profile,
                &crowd,
                duration.unwrap_or_else(|| default_duration_s(n)),
                17,
            );
            let repeats = if n >= 400 { 1 } else { 3 };
            let variants = [
                (
                    "clarabel",
                    config(profile, Mode::Centralized, Solver::Clarabel, &crowd),
                ),
                (
                    "active set",
                    config(profile, Mode::Centralized, Solver::ActiveSet, &crowd),
                ),
                (
                    "interior point",
                    config(profile, Mode::Centralized, Solver::Interior, &crowd),
                ),
                (
                    "decentralized",
                    config(profile, Mode::Decentralized, Solver::Interior, &crowd),
                ),
            ];
            // TWIN_BARRIER_VARIANT=<name> times only that one (for profiling).
            let only_variant = std::env::var("TWIN_BARRIER_VARIANT").ok();
            let variants: Vec<_> = variants
                .into_iter()
                .filter(|(name, _)| only_variant.as_deref().is_none_or(|v| v == *name))
                .collect();
            let timings: Vec<Timing> = variants
                .iter()
                .map(|(_, cfg)| time(cfg, &rec, repeats))
                .collect();
            let base_mean = mean(&timings[0].step_ms);
            for ((name, _), t) in variants.iter().zip(&timings) {
                let mut sorted = t.step_ms.clone();
                sorted.sort_by(f64::total_cmp);
                let m = mean(&t.step_ms);
                let diff = if *name == "decentralized" {
                    "-".to_string()
                } else {
                    format!(
                        "{:.1e}",
                        max_difference(profile, &t.commands, &timings[0].commands)
                    )
                };
                println!(
                    "| {n:3} | {:5} | {:3}/{n:<3} | {name:14} | {m:7.3} | {:6.3} | {:6.3} | {:6.3} | {:8.3} | {:19.1}x | {:9.1} | {:11.1} | {:16.1} | {:19.2} | {:19.2} | {:23.2} | {:13} | {:9} | {:19.2} | {:7} | {:6} | {diff:>19} | {:7.3} | {:11.3} | {:13.3} | {:12.3} |",
                    rec.poses.len(),
                    rec.arrived,
                    percentile(&sorted, 0.5),
                    percentile(&sorted, 0.9),
                    percentile(&sorted, 0.99),
                    sorted.last().copied().unwrap_or(0.0),
                    base_mean / m,
                    t.rows_kept,
                    t.pivots,
                    t.changes,
                    t.factorizations,
                    t.ipm_iterations,
                    t.ipm_factorizations,
                    t.ipm_handovers,
                    t.fallbacks,
                    t.clarabel_calls,
                    t.relaxed,
                    t.braked,
                    t.rows_ms,
                    t.ipm_rows_ms,
                    t.ipm_factor_ms,
                    t.ipm_solve_ms,
                );
            }
        }
    }
    println!(
        "\ntargets: centralized N = 100 <= 1 ms per step (both profiles, exact), N = 400 <= 5 ms; decentralized N = 400 <= 1 ms"
    );
}

/// 20 s + N / 10 s, but 20 s for N >= 400: the clarabel baseline takes
/// tens of ms per step there, and the crowd is jammed long before.
fn default_duration_s(n: usize) -> f64 {
    if n >= 400 {
        20.0
    } else {
        20.0 + n as f64 / 10.0
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}
