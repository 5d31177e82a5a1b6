//! `cargo bench -p twin-barrier`: ms per filter call, N = 10 .. 1000,
//! centralized dense (the baseline: every row, one clarabel QP), centralized
//! pruned, and decentralized (all robots), on the same recorded states.
//!
//! Scene: robots at the Robotarium's density of 50 per 3.2 m x 2.0 m, placed
//! at random at least 1.1 D_s apart, each driving to another's start (random
//! permutation: crossing traffic) at 0.75 alpha (0.15 m/s for rps, its position controller's limit)
//! inside walls. The states of 60 steps (2 s) after 1 s of driving are
//! recorded under the pruned filter; every variant is timed on those inputs.
//!
//! `TWIN_BARRIER_DENSE_MAX_N` (default 1000) skips dense runs above it.

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_barrier::{BarrierConfig, Boundary, Mode, Profile, SafetyFilter};

const DT_S: f64 = 1.0 / 30.0;
/// Each batch is timed this many times; the fastest counts.
const REPEATS: usize = 3;

struct Recording {
    states: Vec<Vec<[f64; 2]>>,
    commands: Vec<Vec<[f64; 2]>>,
    boundary: Boundary,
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

fn record(profile: Profile, n: usize, seed: u64) -> Recording {
    let defaults = BarrierConfig::builder(profile).build().unwrap();
    let (ds, speed_mps) = (
        defaults.safety_distance_m(),
        0.75 * defaults.speed_limit_mps(),
    );
    let area = n as f64 * 3.2 * 2.0 / 50.0;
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

/// CPU time of this thread (s): on a shared machine it leaves out the time
/// other processes held the core.
fn thread_cpu_s() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// Mean ms per call over the first `calls` recorded steps, and mean
/// (rows kept, clusters solved).
fn time(
    profile: Profile,
    rec: &Recording,
    mode: Mode,
    pruning: bool,
    calls: usize,
) -> (f64, f64, f64, f64) {
    let cfg = BarrierConfig::builder(profile)
        .boundary(rec.boundary)
        .mode(mode)
        .pruning(pruning)
        .build()
        .unwrap();
    let mut filter = SafetyFilter::new(cfg);
    // One untimed call to size the buffers.
    filter
        .filter_positions(&rec.states[0], &rec.commands[0])
        .unwrap();
    let (mut rows, mut solved, mut qps) = (0.0, 0.0, 0.0);
    let mut best_s = f64::INFINITY;
    for _ in 0..REPEATS {
        (rows, solved, qps) = (0.0, 0.0, 0.0);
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
        best_s = best_s.min(s);
    }
    let ms = best_s * 1e3 / calls as f64;
    if std::env::var("TWIN_BARRIER_DEBUG").is_ok() {
        let out = filter.output();
        eprintln!(
            "{mode:?} pruning={pruning} n={} last call: {:?} counters {:?}",
            rec.states[0].len(),
            out.stats,
            filter.counters()
        );
    }
    let per_call = |v: f64| v / calls as f64;
    (ms, per_call(rows), per_call(solved), per_call(qps))
}

fn main() {
    let dense_max: usize = std::env::var("TWIN_BARRIER_DENSE_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let only_n: Option<usize> = std::env::var("TWIN_BARRIER_N")
        .ok()
        .and_then(|v| v.parse().ok());
    let only_profile = std::env::var("TWIN_BARRIER_PROFILE").ok();
    for profile in [Profile::Rps, Profile::Paper] {
        if only_profile
            .as_deref()
            .is_some_and(|p| !format!("{profile:?}").eq_ignore_ascii_case(p))
        {
            continue;
        }
        println!(
            "\nprofile {profile:?}, single integrators, walls, 50 robots per 6.4 m^2, CPU ms per call (one thread; fastest of 3 batches)"
        );
        println!(
            "| N    | dense ms | pruned ms | speed-up | decentr. ms | dense rows | kept rows | clusters solved | clarabel calls |"
        );
        println!(
            "|------|----------|-----------|----------|-------------|------------|-----------|-----------------|----------------|"
        );
        for n in [10usize, 40, 100, 400, 1000] {
            if only_n.is_some_and(|m| m != n) {
                continue;
            }
            let rec = record(profile, n, 42);
            let calls = rec.states.len();
            let dense_calls = match n {
                0..=100 => calls,
                101..=400 => 3,
                _ => 1,
            };
            let dense = (n <= dense_max)
                .then(|| time(profile, &rec, Mode::Centralized, false, dense_calls));
            let pruned = time(profile, &rec, Mode::Centralized, true, calls);
            let dec = time(profile, &rec, Mode::Decentralized, true, calls);
            let dense_rows = n * (n - 1) / 2 + 4 * n;
            let (dense_ms, ratio) = match dense {
                Some((ms, ..)) => (format!("{ms:8.3}"), format!("{:7.0}x", ms / pruned.0)),
                None => ("       -".to_string(), "       -".to_string()),
            };
            println!(
                "| {n:4} | {dense_ms} | {:9.4} | {ratio} | {:11.4} | {dense_rows:10} | {:9.1} | {:15.1} | {:14.2} |",
                pruned.0, dec.0, pruned.1, pruned.2, pruned.3
            );
        }
    }
}
