//! The safety-filter stage.
//!
//! Until the barrier certificates are wired in, the filter passes commands
//! through, except that a non-finite command brakes its robot to zero (and
//! is reported): the stage never outputs NaN.

use serde::Serialize;

use crate::scene::Scene;
use twin_control::mapping::uni_to_si;

/// How the filter fared in one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyStatus {
    /// Barriers bypassed (or not yet wired in): commands pass unchanged.
    PassThrough,
    /// Some robots' commands were not finite: those robots were braked.
    NonFiniteInput,
}

impl SafetyStatus {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            SafetyStatus::PassThrough => "pass_through",
            SafetyStatus::NonFiniteInput => "non_finite_input",
        }
    }
}

/// The safety filter of a run.
#[derive(Debug, Clone)]
pub struct SafetyStage {
    projection_distance_m: f64,
}

impl SafetyStage {
    /// The filter `scene` asks for.
    #[must_use]
    pub fn new(scene: &Scene) -> Self {
        Self {
            projection_distance_m: scene.safety.projection_distance_m,
        }
    }

    /// Filters `nominal` unicycle commands of robots at `poses` into `safe`,
    /// filling `modified`, `deviation_mps` and `braked` per robot.
    pub fn filter(
        &mut self,
        poses: &[[f64; 3]],
        nominal: &[[f64; 2]],
        safe: &mut Vec<[f64; 2]>,
        modified: &mut [bool],
        deviation_mps: &mut [f64],
        braked: &mut [bool],
    ) -> SafetyStatus {
        safe.clear();
        let mut status = SafetyStatus::PassThrough;
        for (i, u) in nominal.iter().enumerate() {
            if u.iter().all(|v| v.is_finite()) {
                safe.push(*u);
                modified[i] = false;
                deviation_mps[i] = 0.0;
                braked[i] = false;
            } else {
                safe.push([0.0, 0.0]);
                modified[i] = true;
                deviation_mps[i] = 0.0;
                braked[i] = true;
                status = SafetyStatus::NonFiniteInput;
            }
        }
        // Deviation is measured at the projection point, in m/s.
        for i in 0..nominal.len() {
            if !braked[i] {
                let a = uni_to_si(nominal[i], poses[i], self.projection_distance_m);
                let b = uni_to_si(safe[i], poses[i], self.projection_distance_m);
                deviation_mps[i] = (a[0] - b[0]).hypot(a[1] - b[1]);
            }
        }
        status
    }
}
