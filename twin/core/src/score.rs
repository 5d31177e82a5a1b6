//! Damage and safety scores, as the Robotarium paper defines them.
//!
//! Robot `i`'s damage is the work-energy approximation
//!
//! ```text
//! D_i = sum_k I_i(k dt) * m/2 * (v_i(k dt)^2 - v_i((k+1) dt)^2)
//! ```
//!
//! where `I_i(k dt)` is 1 while robot `i` is in contact with anything (a
//! contact with a positive impulse during step `k`) and `v_i` is its speed
//! at the step boundaries. A contact step in which the robot gains speed
//! (it is pushed) contributes nothing rather than a negative amount, so that
//! `D_i >= 0` and the scores lie in `(-inf, 1]` as the paper states.
//! The experiment's damage is `D = sum_i D_i`; its safety score is
//! `S = 1 - D / D_max`, robot `i`'s is `s_i = 1 - D_i / d_i,max`, and the
//! experiment may run without online barriers iff `S > 0` and every
//! `s_i > 0`.

use serde::Serialize;

use crate::scene::DamageThresholds;

/// The damage of one robot in one step (J).
#[must_use]
pub fn damage_increment_j(
    mass_kg: f64,
    speed_before_mps: f64,
    speed_after_mps: f64,
    in_contact: bool,
) -> f64 {
    if in_contact {
        (0.5 * mass_kg * (speed_before_mps * speed_before_mps - speed_after_mps * speed_after_mps))
            .max(0.0)
    } else {
        0.0
    }
}

/// Accumulates damage over a run.
#[derive(Debug, Clone)]
pub struct DamageMeter {
    mass_kg: f64,
    speed_mps: Vec<f64>,
    damage_j: Vec<f64>,
    increment_j: Vec<f64>,
}

impl DamageMeter {
    /// A meter for robots of mass `mass_kg` starting at `speeds_mps`.
    #[must_use]
    pub fn new(mass_kg: f64, speeds_mps: &[f64]) -> Self {
        let n = speeds_mps.len();
        Self {
            mass_kg,
            speed_mps: speeds_mps.to_vec(),
            damage_j: vec![0.0; n],
            increment_j: vec![0.0; n],
        }
    }

    /// Accounts for one step: the speeds at its end and who was in contact.
    pub fn update(&mut self, speeds_after_mps: &[f64], in_contact: &[bool]) {
        for i in 0..self.speed_mps.len() {
            let d = damage_increment_j(
                self.mass_kg,
                self.speed_mps[i],
                speeds_after_mps[i],
                in_contact[i],
            );
            self.increment_j[i] = d;
            self.damage_j[i] += d;
            self.speed_mps[i] = speeds_after_mps[i];
        }
    }

    /// Damage of each robot in the last step (J).
    #[must_use]
    pub fn increments_j(&self) -> &[f64] {
        &self.increment_j
    }

    /// Damage of each robot so far (J).
    #[must_use]
    pub fn damage_j(&self) -> &[f64] {
        &self.damage_j
    }

    /// Total damage so far (J).
    #[must_use]
    pub fn total_j(&self) -> f64 {
        self.damage_j.iter().sum()
    }

    /// The safety scores of the damage so far.
    #[must_use]
    pub fn scores(&self, thresholds: &DamageThresholds) -> SafetyScores {
        SafetyScores::new(&self.damage_j, thresholds)
    }
}

/// `S`, every `s_i`, and the verdict they give.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyScores {
    /// Total damage `D` (J).
    pub damage_j: f64,
    /// `S = 1 - D / D_max`.
    pub safety_score: f64,
    /// `s_i = 1 - D_i / d_i,max`, in scene order.
    pub robot_scores: Vec<f64>,
    /// `S > 0` and every `s_i > 0`.
    pub may_run_without_barriers: bool,
}

impl SafetyScores {
    /// Scores of per-robot damages `damage_j` (J).
    #[must_use]
    pub fn new(damage_j: &[f64], thresholds: &DamageThresholds) -> Self {
        let total: f64 = damage_j.iter().sum();
        let safety_score = 1.0 - total / thresholds.d_max_j;
        let robot_scores: Vec<f64> = damage_j
            .iter()
            .zip(&thresholds.robot_d_max_j)
            .map(|(d, max)| 1.0 - d / max)
            .collect();
        let may_run_without_barriers = safety_score > 0.0 && robot_scores.iter().all(|s| *s > 0.0);
        Self {
            damage_j: total,
            safety_score,
            robot_scores,
            may_run_without_barriers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thresholds() -> DamageThresholds {
        DamageThresholds {
            d_max_j: 0.01,
            robot_d_max_j: vec![0.004, 0.004],
        }
    }

    #[test]
    fn only_contact_steps_count_and_only_losses() {
        let m = 0.06;
        assert_eq!(damage_increment_j(m, 0.2, 0.0, false), 0.0);
        assert!((damage_increment_j(m, 0.2, 0.0, true) - 0.0012).abs() < 1e-15);
        assert_eq!(damage_increment_j(m, 0.0, 0.2, true), 0.0);
    }

    #[test]
    fn scores_and_verdict() {
        let mut meter = DamageMeter::new(0.06, &[0.2, 0.1]);
        meter.update(&[0.0, 0.1], &[true, false]);
        assert!((meter.total_j() - 0.0012).abs() < 1e-15);
        let s = meter.scores(&thresholds());
        assert!((s.safety_score - 0.88).abs() < 1e-12);
        assert!((s.robot_scores[0] - 0.7).abs() < 1e-12 && s.robot_scores[1] == 1.0);
        assert!(s.may_run_without_barriers);
        // A robot over its own threshold fails the verdict though S > 0.
        let s = SafetyScores::new(&[0.005, 0.0], &thresholds());
        assert!(s.safety_score > 0.0 && s.robot_scores[0] < 0.0 && !s.may_run_without_barriers);
    }
}
