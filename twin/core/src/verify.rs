//! Simulation-based verification: Monte Carlo runs of a scene and their
//! expected damage and safety scores.
//!
//! Run `k` of a verification uses the seed `derive_seed(scene.seed, k)`, so
//! its result depends only on the scene and `k`: the same whatever the
//! number of worker threads. Each run draws the scene's noise model afresh
//! (gap coefficients, velocity noise, initial positions, camera
//! observations). The verdict follows the paper: the experiment may run
//! without online barriers iff its expected safety score `E[S] > 0` and
//! every robot's `E[s_i] > 0`.

pub mod shard;

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::{Deserialize, Serialize};

use crate::RobotId;
use crate::checks::{ApiGeneration, CheckCounts, CheckVerdict};
use crate::control::ControllerRegistry;
use crate::noise::derive_seed;
use crate::pipeline::{RunSummary, Twin, TwinError};
use crate::scene::Scene;

/// How to verify.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyOptions {
    /// Number of Monte Carlo runs (the testbed uses 50).
    pub runs: usize,
    /// Worker threads (at least 1).
    pub jobs: usize,
    /// Run with the barrier certificates on (default off: verification
    /// decides whether they may be bypassed).
    pub barriers: bool,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        Self {
            runs: 50,
            jobs: 1,
            barriers: false,
        }
    }
}

/// Mean, spread and range of one quantity over the runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    pub mean: f64,
    /// Sample standard deviation (0 for one run).
    pub std: f64,
    pub min: f64,
    pub max: f64,
    /// 95 % confidence interval of the mean, `mean -+ 1.96 std / sqrt(n)`.
    pub ci95: [f64; 2],
}

impl Stats {
    /// Statistics of `values` (at least one).
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        let n = values.len().max(1) as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = if values.len() > 1 {
            values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        let std = var.sqrt();
        let half = 1.96 * std / n.sqrt();
        Self {
            mean,
            std,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ci95: [mean - half, mean + half],
        }
    }
}

/// One robot over all runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotVerification {
    pub id: RobotId,
    /// `D_i` over the runs (J).
    pub damage_j: Stats,
    /// `s_i` over the runs.
    pub safety_score: Stats,
}

/// The result of a verification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    pub scene: String,
    /// SHA-256 of the scene file: the result holds for this content only.
    pub scene_hash: String,
    pub seed: u64,
    pub runs: usize,
    pub barriers: bool,
    /// Total damage `D` over the runs (J).
    pub damage_j: Stats,
    /// `S` over the runs.
    pub safety_score: Stats,
    pub robots: Vec<RobotVerification>,
    /// The end-of-run checks summed over all runs.
    pub checks: CheckCounts,
    pub checks_verdict: CheckVerdict,
    /// Runs in which the robots collided (any damage).
    pub runs_with_damage: usize,
    /// Smallest centre distance of two robots in any run (m).
    pub min_pair_distance_m: Option<f64>,
    /// `E[S] > 0` and every `E[s_i] > 0`.
    pub may_run_without_barriers: bool,
    /// Why (not): one line per reason.
    pub reasons: Vec<String>,
}

/// What a verification keeps of one run: enough to aggregate it, the same
/// wherever the run was made (another thread, process or machine).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// The run's index `k` (its seed is `derive_seed(seed, k)`).
    pub run: usize,
    /// `D` (J) and `S`.
    pub damage_j: f64,
    pub safety_score: f64,
    /// Per robot, scene order: `[D_i (J), s_i]`.
    pub robots: Vec<[f64; 2]>,
    pub checks: CheckCounts,
    pub min_pair_distance_m: Option<f64>,
}

impl RunRow {
    /// The row of run `run` with summary `s`.
    #[must_use]
    pub fn of(run: usize, s: &RunSummary) -> Self {
        Self {
            run,
            damage_j: s.damage_j,
            safety_score: s.safety_score,
            robots: s
                .robots
                .iter()
                .map(|r| [r.damage_j, r.safety_score])
                .collect(),
            checks: s.checks,
            min_pair_distance_m: s.min_pair_distance_m,
        }
    }
}

/// What a verification's aggregate needs of the scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Basis {
    /// The scene's (or experiment's) name.
    pub name: String,
    /// SHA-256 of the content the result holds for.
    pub content_hash: String,
    /// The base seed of the runs' seeds.
    pub seed: u64,
    pub robot_ids: Vec<RobotId>,
    pub d_max_j: f64,
    pub robot_d_max_j: Vec<f64>,
    /// Whose words the checks' verdict is in, and the time step.
    pub api: ApiGeneration,
    pub dt_s: f64,
}

impl Basis {
    /// The basis of `scene`.
    #[must_use]
    pub fn of(scene: &Scene) -> Self {
        Self {
            name: scene.name.clone(),
            content_hash: scene.content_hash(),
            seed: scene.seed,
            robot_ids: scene.robots.iter().map(|r| r.id).collect(),
            d_max_j: scene.damage.d_max_j,
            robot_d_max_j: scene.damage.robot_d_max_j.clone(),
            api: scene.api_generation(),
            dt_s: scene.dt_s,
        }
    }
}

/// The runs of shard `k` of `n` of a verification of `runs` runs: a
/// contiguous block, the blocks of all shards covering `0..runs` once.
#[must_use]
pub fn shard_runs(runs: usize, k: usize, n: usize) -> std::ops::Range<usize> {
    let n = n.max(1);
    let k = k.min(n - 1);
    (k * runs / n)..((k + 1) * runs / n)
}

/// Runs `options.runs` Monte Carlo runs of `scene`; `on_run` is called
/// (from worker threads) as each run finishes, with the number finished.
pub fn verify(
    scene: &Scene,
    registry: &ControllerRegistry,
    options: &VerifyOptions,
    on_run: &(dyn Fn(usize) + Sync),
) -> Result<Verification, TwinError> {
    let rows = verify_runs(scene, registry, options, 0..options.runs.max(1), on_run)?;
    let mut scene = scene.clone();
    scene.safety.enabled = options.barriers;
    Ok(aggregate_rows(&Basis::of(&scene), options.barriers, &rows))
}

/// Makes the runs `indices` of a verification of `scene` (a shard of it),
/// in index order.
pub fn verify_runs(
    scene: &Scene,
    registry: &ControllerRegistry,
    options: &VerifyOptions,
    indices: std::ops::Range<usize>,
    on_run: &(dyn Fn(usize) + Sync),
) -> Result<Vec<RunRow>, TwinError> {
    let mut scene = scene.clone();
    scene.safety.enabled = options.barriers;
    let count = indices.len();
    // Fail early, on the caller's thread, if the scene cannot run at all.
    Twin::new(&scene, registry, scene.seed)?;

    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunRow, TwinError>>>> =
        Mutex::new((0..count).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..options.jobs.clamp(1, count.max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= count {
                        break;
                    }
                    let k = indices.start + i;
                    let seed = derive_seed(scene.seed, k as u64);
                    let result = Twin::new(&scene, registry, seed).and_then(|mut twin| {
                        let s = twin.run(|_| {});
                        match s.controller_error {
                            Some(e) => Err(TwinError::Controller(format!("run {k}: {e}"))),
                            None => Ok(RunRow::of(k, &s)),
                        }
                    });
                    results.lock().expect("no worker panicked")[i] = Some(result);
                    on_run(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every run ran"))
        .collect()
}

/// Aggregates the summaries of a verification's runs of `scene` (run `k`
/// with seed `derive_seed(scene.seed, k)`), for runs made elsewhere (a
/// script's, in its own process). The robots are the scene's.
#[must_use]
pub fn aggregate(scene: &Scene, options: &VerifyOptions, runs: &[RunSummary]) -> Verification {
    let rows: Vec<RunRow> = runs
        .iter()
        .enumerate()
        .map(|(k, s)| RunRow::of(k, s))
        .collect();
    aggregate_rows(&Basis::of(scene), options.barriers, &rows)
}

/// Aggregates a verification's runs, in the order given (run index order,
/// so that a verification made in shards is the same, bit for bit).
#[must_use]
pub fn aggregate_rows(basis: &Basis, barriers: bool, runs: &[RunRow]) -> Verification {
    let column = |f: &dyn Fn(&RunRow) -> f64| Stats::of(&runs.iter().map(f).collect::<Vec<_>>());
    let damage_j = column(&|r| r.damage_j);
    let safety_score = column(&|r| r.safety_score);
    let robots: Vec<RobotVerification> = basis
        .robot_ids
        .iter()
        .enumerate()
        .map(|(i, id)| RobotVerification {
            id: *id,
            damage_j: column(&|r| r.robots[i][0]),
            safety_score: column(&|r| r.robots[i][1]),
        })
        .collect();
    let mut checks = CheckCounts::default();
    runs.iter().for_each(|r| checks.add(&r.checks));
    let mut reasons = Vec::new();
    if safety_score.mean <= 0.0 {
        reasons.push(format!(
            "expected safety score E[S] = {:.3} <= 0 (expected damage {:.6} J, D_max {:.6} J)",
            safety_score.mean, damage_j.mean, basis.d_max_j
        ));
    }
    for (r, d_max) in robots.iter().zip(&basis.robot_d_max_j) {
        if r.safety_score.mean <= 0.0 {
            reasons.push(format!(
                "robot {}: expected s_i = {:.3} <= 0 (expected damage {:.6} J, d_i,max {:.6} J)",
                r.id, r.safety_score.mean, r.damage_j.mean, d_max
            ));
        }
    }
    let may = reasons.is_empty();
    if may {
        reasons.push(format!(
            "E[S] = {:.3} > 0 and every E[s_i] > 0 (lowest {:.3}) over {} runs",
            safety_score.mean,
            robots
                .iter()
                .map(|r| r.safety_score.mean)
                .fold(f64::INFINITY, f64::min),
            runs.len()
        ));
    }
    Verification {
        scene: basis.name.clone(),
        scene_hash: basis.content_hash.clone(),
        seed: basis.seed,
        runs: runs.len(),
        barriers,
        damage_j,
        safety_score,
        robots,
        checks_verdict: checks.verdict(basis.api, basis.dt_s),
        checks,
        runs_with_damage: runs.iter().filter(|r| r.damage_j > 0.0).count(),
        min_pair_distance_m: runs
            .iter()
            .filter_map(|r| r.min_pair_distance_m)
            .reduce(f64::min),
        may_run_without_barriers: may,
        reasons,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_by_hand() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.mean, 2.5);
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!((s.min, s.max), (1.0, 4.0));
        let half = 1.96 * s.std / 2.0;
        assert!(
            (s.ci95[0] - (2.5 - half)).abs() < 1e-12 && (s.ci95[1] - (2.5 + half)).abs() < 1e-12
        );
        let one = Stats::of(&[7.0]);
        assert_eq!((one.mean, one.std, one.ci95), (7.0, 0.0, [7.0, 7.0]));
    }
}
