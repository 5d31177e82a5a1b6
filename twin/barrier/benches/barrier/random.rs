//! Random placements: CPU ms per filter call for N = 10 .. 1000:
//! centralized dense (the first baseline: every row in one clarabel QP,
//! always solved), centralized pruned with clarabel over a working set (the
//! second baseline, the previous solver path), centralized pruned with the
//! active-set method (this crate's default), and decentralized (all robots
//! together), on the same recorded states, in one run.
//!
//! Scene: single integrators in walls at the Robotarium's density, 50
//! robots per 3.2 m x 2.0 m ("crowded", its maximum) or 20 ("typical"),
//! placed at random at least 1.1 D_s apart, each driving to another's start
//! (a random permutation: crossing traffic) at 0.75 alpha (0.15 m/s for rps,
//! its position controller's limit). The states of 60 steps (2 s) after 1 s
//! of driving are recorded under the pruned filter; every variant is timed
//! on those inputs, consecutively, as the twin calls it.
//!
//! Times are this thread's CPU time (the machine is shared), the fastest of
//! 3 batches; dense N >= 400 is one call. Environment:
//! `TWIN_BARRIER_DENSE_MAX_N` (default 400; dense N = 1000 takes minutes).

use std::time::Instant;

use crate::{Only, thread_cpu_s};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_barrier::{BarrierConfig, Boundary, Mode, Profile, SafetyFilter};

const DT_S: f64 = 1.0 / 30.0;
const ARENA_M2: f64 = 3.2 * 2.0;

struct Recording {
    states: Vec<Vec<[f64; 2]>>,
    commands: Vec<Vec<[f64; 2]>>,
    boundary: Boundary,
}

struct Timing {
    ms: f64,
    rows_kept: f64,
    clusters_solved: f64,
    clarabel_calls: f64,
}

fn nominal(pos: &[[f64; 2]], goals: &[[f64; 2]], speed_mps: f64) -> Vec<[f64; 2]> {
    pos.iter()
        .zip(goals)
        .map(|(p, g)| {
            let u = [g[0] - p[0], g[1] - p[1]];
            let n = u[0].hypot(u[1]).max(1e-12);
            let s = (speed_mps / n).min(1.0);
            [u[0] * s, u[1] * s]
        })
        .collect()
}

fn record(profile: Profile, n: usize, per_arena: f64, seed: u64) -> Recording {
    let defaults = BarrierConfig::builder(profile).build().unwrap();
    let (ds, speed_mps) = (
        defaults.safety_distance_m(),
        0.75 * defaults.speed_limit_mps(),
    );
    let area = n as f64 * ARENA_M2 / per_arena;
    let (w, h) = ((area * 1.6).sqrt(), (area / 1.6).sqrt());
    let boundary = Boundary::from_array([-w / 2.0, w / 2.0, -h / 2.0, h / 2.0]);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pos: Vec<[f64; 2]> = Vec::new();
    while pos.len() < n {
        let p = [
            rng.random_range(-w / 2.0 + ds..w / 2.0 - ds),
            rng.random_range(-h / 2.0 + ds..h / 2.0 - ds),
        ];
        if pos
            .iter()
            .all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 1.1 * ds)
        {
            pos.push(p);
        }
    }
    let mut idx: Vec<usize> = (0..n).collect();
    for k in (1..n).rev() {
        idx.swap(k, rng.random_range(0..=k));
    }
    let goals: Vec<[f64; 2]> = idx.iter().map(|&k| pos[k]).collect();
    let cfg = BarrierConfig::builder(profile)
        .boundary(boundary)
        .build()
        .unwrap();
    let mut filter = SafetyFilter::new(cfg);
    let mut rec = Recording {
        states: Vec::new(),
        commands: Vec::new(),
        boundary,
    };
    for step in 0..90 {
        let u_hat = nominal(&pos, &goals, speed_mps);
        if step >= 30 {
            rec.states.push(pos.clone());
            rec.commands.push(u_hat.clone());
        }
        let out = filter.filter_positions(&pos, &u_hat).unwrap();
        for (p, u) in pos.iter_mut().zip(&out.commands) {
            p[0] += DT_S * u[0];
            p[1] += DT_S * u[1];
        }
    }
    rec
}

/// Mean per call over the first `calls` recorded steps, fastest of `repeats`.
fn time(
    profile: Profile,
    rec: &Recording,
    mode: Mode,
    pruning: bool,
    active_set: bool,
    calls: usize,
    repeats: usize,
) -> Timing {
    let cfg = BarrierConfig::builder(profile)
        .boundary(rec.boundary)
        .mode(mode)
        .pruning(pruning)
        .active_set(active_set)
        .build()
        .unwrap();
    let mut best = Timing {
        ms: f64::INFINITY,
        rows_kept: 0.0,
        clusters_solved: 0.0,
        clarabel_calls: 0.0,
    };
    for _ in 0..repeats {
        let mut filter = SafetyFilter::new(cfg.clone());
        let (mut rows, mut solved, mut qps) = (0.0, 0.0, 0.0);
        let (wall, cpu) = (Instant::now(), thread_cpu_s());
        for k in 0..calls {
            let out = filter
                .filter_positions(&rec.states[k], &rec.commands[k])
                .unwrap();
            rows += out.stats.rows_kept as f64;
            solved += out.stats.clusters_solved as f64;
            qps += out.stats.clarabel_solves as f64;
        }
        let s = match (cpu, thread_cpu_s()) {
            (Some(a), Some(b)) => b - a,
            _ => wall.elapsed().as_secs_f64(),
        };
        let c = calls as f64;
        if s * 1e3 / c < best.ms {
            best = Timing {
                ms: s * 1e3 / c,
                rows_kept: rows / c,
                clusters_solved: solved / c,
                clarabel_calls: qps / c,
            };
        }
    }
    best
}

pub fn run(only: &Only) {
    let dense_max: usize = std::env::var("TWIN_BARRIER_DENSE_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(400);
    for profile in [Profile::Rps, Profile::Paper] {
        if !only.profile(profile) {
            continue;
        }
        for (density, per_arena) in [("crowded", 50.0), ("typical", 20.0)] {
            println!(
                "\n{profile:?} profile defaults, {density}: {per_arena} robots per 6.4 m^2; CPU ms per call, one thread"
            );
            println!(
                "| N    | dense ms  | clarabel ms | pruned ms | dense/pruned | clarabel/pruned | decentr. ms | dense rows | kept rows | clusters solved | clarabel calls |"
            );
            println!(
                "|------|-----------|-------------|-----------|--------------|-----------------|-------------|------------|-----------|-----------------|----------------|"
            );
            for n in [10usize, 40, 100, 400, 1000] {
                if !only.n(n) {
                    continue;
                }
                let rec = record(profile, n, per_arena, 42);
                let calls = rec.states.len();
                let dense = (n <= dense_max).then(|| match n {
                    0..=100 => time(profile, &rec, Mode::Centralized, false, false, calls, 3),
                    _ => time(profile, &rec, Mode::Centralized, false, false, 1, 1),
                });
                let clarabel = time(profile, &rec, Mode::Centralized, true, false, calls, 3);
                let pruned = time(profile, &rec, Mode::Centralized, true, true, calls, 3);
                let dec = time(profile, &rec, Mode::Decentralized, true, true, calls, 3);
                let dense_rows = n * (n - 1) / 2 + 4 * n;
                let (dense_ms, ratio) = match dense {
                    Some(t) => (
                        format!("{:9.3}", t.ms),
                        format!("{:11.0}x", t.ms / pruned.ms),
                    ),
                    None => (format!("{:>9}", "-"), format!("{:>12}", "-")),
                };
                println!(
                    "| {n:4} | {dense_ms} | {:11.4} | {:9.4} | {ratio} | {:14.1}x | {:11.4} | {dense_rows:10} | {:9.1} | {:15.1} | {:14.2} |",
                    clarabel.ms,
                    pruned.ms,
                    clarabel.ms / pruned.ms,
                    dec.ms,
                    pruned.rows_kept,
                    pruned.clusters_solved,
                    pruned.clarabel_calls
                );
            }
        }
    }
}
