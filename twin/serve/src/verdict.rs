//! The service's decision on a verification: may the experiment run?
//!
//! It is rejected when the Monte Carlo runs show the testbed's hard errors
//! (its server-side verifier's `RobotsOutsideBoundaries` and
//! `RobotsTooClose`, counted as the experiment's API generation counts
//! them, on average per run over the limit), or when it asks to run without
//! online barriers and the verdict (`E[S] > 0` and every `E[s_i] > 0`)
//! says it may not. A script that fails or runs past 1.5 x its declared
//! duration fails its verification outright (see `runner`).

use serde::{Deserialize, Serialize};
use twin_core::RobotId;
use twin_core::checks::{ApiGeneration, CheckCounts};

use crate::config::TestbedLimits;

/// The parts of `verification.json` the decision reads.
#[derive(Debug, Clone, Deserialize)]
pub struct VerificationFile {
    pub runs: u64,
    pub barriers: bool,
    pub may_run_without_barriers: bool,
    #[serde(default)]
    pub reasons: Vec<String>,
    pub damage_j: Stat,
    pub safety_score: Stat,
    #[serde(default)]
    pub robots: Vec<RobotStats>,
    pub checks: Counts,
    pub runs_with_damage: u64,
    pub min_pair_distance_m: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Stat {
    pub mean: f64,
}

#[derive(Debug, Clone, Deserialize)]
pub struct RobotStats {
    pub id: RobotId,
    pub damage_j: Stat,
    pub safety_score: Stat,
}

/// `CheckCounts` as serialized.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct Counts {
    pub iterations: u64,
    pub steps: u64,
    pub outside_boundaries_steps: u64,
    pub too_close_steps: u64,
    pub too_close_pairs: u64,
    pub actuator_limit_steps: u64,
    pub outside_boundaries_robot_max: u64,
    pub too_close_robot_max: u64,
}

impl Counts {
    fn counts(&self) -> CheckCounts {
        CheckCounts {
            iterations: self.iterations,
            steps: self.steps,
            outside_boundaries_steps: self.outside_boundaries_steps,
            too_close_steps: self.too_close_steps,
            too_close_pairs: self.too_close_pairs,
            actuator_limit_steps: self.actuator_limit_steps,
            outside_boundaries_robot_max: self.outside_boundaries_robot_max,
            too_close_robot_max: self.too_close_robot_max,
        }
    }
}

/// The decision, as stored (`verdict.json`, the experiment's `verdict`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// Whether the experiment goes on to the run queue.
    pub accepted: bool,
    /// Why not (empty when accepted).
    pub rejections: Vec<String>,
    pub runs: u64,
    /// The experiment asked to run without the twin's online barriers.
    pub barriers_off_requested: bool,
    /// The paper's verdict over the runs.
    pub may_run_without_barriers: bool,
    /// The verdict's reasons, as `twin verify` words them.
    pub verification_reasons: Vec<String>,
    pub expected_damage_j: f64,
    pub expected_safety_score: f64,
    pub robots: Vec<RobotDigest>,
    /// The testbed's error counts, on average per run.
    pub outside_boundaries_per_run: f64,
    pub too_close_per_run: f64,
    pub runs_with_damage: u64,
    pub min_pair_distance_m: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotDigest {
    pub id: RobotId,
    pub expected_damage_j: f64,
    pub expected_safety_score: f64,
}

/// Decides on `v` for an experiment in `api` that keeps (`barriers`) or
/// drops the online barriers.
#[must_use]
pub fn decide(
    v: &VerificationFile,
    barriers: bool,
    api: ApiGeneration,
    limits: &TestbedLimits,
) -> Decision {
    let runs = v.runs.max(1) as f64;
    let (outside, close) = v.checks.counts().error_counts(api);
    let (outside, close) = (outside as f64 / runs, close as f64 / runs);
    let mut rejections = Vec::new();
    if outside > limits.max_outside_boundaries_steps {
        rejections.push(format!(
            "RobotsOutsideBoundaries: {outside:.1} steps per run with a robot outside the boundaries on average (the testbed allows {})",
            limits.max_outside_boundaries_steps
        ));
    }
    if close > limits.max_too_close_steps {
        rejections.push(format!(
            "RobotsTooClose: {close:.1} too-close counts per run on average (the testbed allows {})",
            limits.max_too_close_steps
        ));
    }
    if !barriers && !v.may_run_without_barriers {
        rejections.push(format!(
            "it asks to run without online barriers, but its verification says it may not: {}",
            v.reasons.join("; ")
        ));
    }
    Decision {
        accepted: rejections.is_empty(),
        rejections,
        runs: v.runs,
        barriers_off_requested: !barriers,
        may_run_without_barriers: v.may_run_without_barriers,
        verification_reasons: v.reasons.clone(),
        expected_damage_j: v.damage_j.mean,
        expected_safety_score: v.safety_score.mean,
        robots: v
            .robots
            .iter()
            .map(|r| RobotDigest {
                id: r.id,
                expected_damage_j: r.damage_j.mean,
                expected_safety_score: r.safety_score.mean,
            })
            .collect(),
        outside_boundaries_per_run: outside,
        too_close_per_run: close,
        runs_with_damage: v.runs_with_damage,
        min_pair_distance_m: v.min_pair_distance_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(may: bool, outside: u64, pairs: u64, robot_max: u64) -> VerificationFile {
        serde_json::from_value(serde_json::json!({
            "runs": 4, "barriers": false, "may_run_without_barriers": may,
            "reasons": ["expected safety score E[S] = -0.5 <= 0"],
            "damage_j": {"mean": 0.1}, "safety_score": {"mean": if may { 0.9 } else { -0.5 }},
            "robots": [{"id": 3, "damage_j": {"mean": 0.1}, "safety_score": {"mean": 0.2}}],
            "checks": {"iterations": 400, "steps": 400, "outside_boundaries_steps": outside,
                       "too_close_steps": pairs, "too_close_pairs": pairs,
                       "outside_boundaries_robot_max": 0, "too_close_robot_max": robot_max},
            "runs_with_damage": 1, "min_pair_distance_m": 0.1
        }))
        .unwrap()
    }

    #[test]
    fn barriers_off_needs_a_passing_verdict() {
        let l = TestbedLimits::default();
        let d = decide(&file(false, 0, 0, 0), false, ApiGeneration::V2, &l);
        assert!(!d.accepted);
        assert!(
            d.rejections[0].contains("without online barriers"),
            "{:?}",
            d.rejections
        );
        assert!(d.rejections[0].contains("E[S]"));
        // With barriers kept, the same verdict does not stop it.
        assert!(decide(&file(false, 0, 0, 0), true, ApiGeneration::V2, &l).accepted);
        assert!(decide(&file(true, 0, 0, 0), false, ApiGeneration::V2, &l).accepted);
    }

    #[test]
    fn the_testbeds_limits_per_run_in_the_generations_count() {
        let l = TestbedLimits::default();
        // 4 runs: 400 pairs is 100 per run (allowed), 404 is 101 (not).
        assert!(decide(&file(true, 0, 400, 0), true, ApiGeneration::V2, &l).accepted);
        let d = decide(&file(true, 0, 404, 0), true, ApiGeneration::V2, &l);
        assert!(
            d.rejections[0].starts_with("RobotsTooClose"),
            "{:?}",
            d.rejections
        );
        assert_eq!(d.too_close_per_run, 101.0);
        // v1 counts the worst robot instead of pairs.
        assert!(decide(&file(true, 0, 404, 0), true, ApiGeneration::V1, &l).accepted);
        assert!(!decide(&file(true, 0, 0, 800), true, ApiGeneration::V1, &l).accepted);
        let d = decide(&file(true, 1000, 0, 0), true, ApiGeneration::V2, &l);
        assert!(d.rejections[0].starts_with("RobotsOutsideBoundaries"));
    }
}
