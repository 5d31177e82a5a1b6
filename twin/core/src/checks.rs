//! The testbed simulator's end-of-run checks.
//!
//! Every step counts once per kind of violation, whatever the number of
//! robots involved:
//! - **outside boundaries**: a robot's centre outside the arena boundary;
//! - **too close**: two robots whose points `offset_m` ahead of their
//!   centres are within `too_close_m` (the simulator's 0.025 m and 0.135 m
//!   for its 0.11 m robots; `too_close_m` is the diameter plus 0.025 m);
//! - **actuator limits**: a command asking a wheel for more than its
//!   maximum speed.
//!
//! The first two are hard errors (the experiment "will not run on the
//! Robotarium"), the last a warning with the percentage of steps.

use serde::Serialize;

use crate::proximity::Sweep;
use crate::scene::Scene;

/// Forward offset of the collision-check point (m), as the testbed.
pub const COLLISION_OFFSET_M: f64 = 0.025;

/// Thresholds of the checks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckSettings {
    /// `[x_min, x_max, y_min, y_max]` (m).
    pub boundary: [f64; 4],
    /// Too close when the offset points are within this distance (m).
    pub too_close_m: f64,
    /// Forward offset of the check points from the centres (m).
    pub offset_m: f64,
}

impl CheckSettings {
    /// The checks for `scene`'s arena and robots.
    #[must_use]
    pub fn for_scene(scene: &Scene) -> Self {
        Self {
            boundary: scene.arena.boundary,
            too_close_m: scene.model.diameter_m + COLLISION_OFFSET_M,
            offset_m: COLLISION_OFFSET_M,
        }
    }
}

/// Steps with each kind of violation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CheckCounts {
    pub steps: u64,
    pub outside_boundaries_steps: u64,
    pub too_close_steps: u64,
    pub actuator_limit_steps: u64,
}

/// What one step violated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StepViolations {
    pub outside_boundaries: bool,
    pub too_close: bool,
    pub actuator_limit: bool,
}

/// The checks' conclusion, worded as the testbed's simulator does.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckVerdict {
    /// Hard errors: any one means the experiment will not run.
    pub errors: Vec<String>,
    pub warnings: Vec<String>,
    /// True when there are no errors.
    pub passed: bool,
    pub message: String,
}

impl CheckCounts {
    /// Adds another count (e.g. of another Monte Carlo run).
    pub fn add(&mut self, other: &CheckCounts) {
        self.steps += other.steps;
        self.outside_boundaries_steps += other.outside_boundaries_steps;
        self.too_close_steps += other.too_close_steps;
        self.actuator_limit_steps += other.actuator_limit_steps;
    }

    /// The verdict of these counts.
    #[must_use]
    pub fn verdict(&self) -> CheckVerdict {
        let mut errors = Vec::new();
        if self.outside_boundaries_steps > 0 {
            errors.push(format!(
                "Simulation had {} steps with robots outside the boundaries.",
                self.outside_boundaries_steps
            ));
        }
        if self.too_close_steps > 0 {
            errors.push(format!(
                "Simulation had {} steps with robots too close to each other (collisions).",
                self.too_close_steps
            ));
        }
        let mut warnings = Vec::new();
        if self.actuator_limit_steps > 0 {
            let pct = 100.0 * self.actuator_limit_steps as f64 / self.steps.max(1) as f64;
            warnings.push(format!(
                "Actuator limits were exceeded in {} steps ({pct:.1} % of the simulation): the robots will saturate their wheels.",
                self.actuator_limit_steps
            ));
        }
        let passed = errors.is_empty();
        let message = if passed {
            "No errors in your simulation! Acceptance of your experiment is likely!".to_string()
        } else {
            "Your simulation will not run on the Robotarium.".to_string()
        };
        CheckVerdict {
            errors,
            warnings,
            passed,
            message,
        }
    }
}

/// Runs the checks step by step.
#[derive(Debug, Clone)]
pub struct Checker {
    settings: CheckSettings,
    counts: CheckCounts,
    sweep: Sweep,
    points: Vec<[f64; 2]>,
}

impl Checker {
    #[must_use]
    pub fn new(settings: CheckSettings) -> Self {
        Self {
            settings,
            counts: CheckCounts::default(),
            sweep: Sweep::default(),
            points: Vec::new(),
        }
    }

    /// Checks one step's poses `[x, y, theta]` and whether each robot's
    /// command exceeded its wheel limits.
    pub fn check_step(&mut self, poses: &[[f64; 3]], actuator_exceeded: &[bool]) -> StepViolations {
        let b = self.settings.boundary;
        let outside_boundaries = poses
            .iter()
            .any(|p| p[0] < b[0] || p[0] > b[1] || p[1] < b[2] || p[1] > b[3]);
        let off = self.settings.offset_m;
        self.points.clear();
        self.points.extend(
            poses
                .iter()
                .map(|p| [p[0] + off * p[2].cos(), p[1] + off * p[2].sin()]),
        );
        let too_close = self
            .sweep
            .any_within(&self.points, self.settings.too_close_m);
        let actuator_limit = actuator_exceeded.iter().any(|a| *a);
        let c = &mut self.counts;
        c.steps += 1;
        c.outside_boundaries_steps += u64::from(outside_boundaries);
        c.too_close_steps += u64::from(too_close);
        c.actuator_limit_steps += u64::from(actuator_limit);
        StepViolations {
            outside_boundaries,
            too_close,
            actuator_limit,
        }
    }

    /// The counts so far.
    #[must_use]
    pub fn counts(&self) -> CheckCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Checker {
        Checker::new(CheckSettings {
            boundary: [-1.6, 1.6, -1.0, 1.0],
            too_close_m: 0.135,
            offset_m: 0.025,
        })
    }

    #[test]
    fn hand_built_trajectory_counts() {
        let mut c = checker();
        // Step 0: all fine. Two robots 0.3 m apart facing away.
        assert_eq!(
            c.check_step(&[[0.0, 0.0, 0.0], [-0.3, 0.0, 0.0]], &[false, false]),
            StepViolations::default()
        );
        // Step 1: robot 1 outside (x < -1.6), and an actuator limit.
        let v = c.check_step(&[[0.0, 0.0, 0.0], [-1.61, 0.0, 0.0]], &[false, true]);
        assert!(v.outside_boundaries && v.actuator_limit && !v.too_close);
        // Step 2: centres 0.16 m apart but facing each other: offset points
        // 0.11 m apart, too close.
        let v = c.check_step(
            &[[0.0, 0.0, std::f64::consts::PI], [-0.16, 0.0, 0.0]],
            &[false, false],
        );
        assert!(v.too_close && !v.outside_boundaries);
        // Step 3: the same centres facing away: offset points 0.21 m apart.
        let v = c.check_step(
            &[[0.0, 0.0, 0.0], [-0.16, 0.0, std::f64::consts::PI]],
            &[false, false],
        );
        assert!(!v.too_close);
        // Step 4: exactly 0.135 apart counts (inclusive, as `<=`).
        let v = c.check_step(
            &[
                [0.135, 0.0, -std::f64::consts::FRAC_PI_2],
                [0.0, 0.0, -std::f64::consts::FRAC_PI_2],
            ],
            &[false, false],
        );
        assert!(v.too_close);
        assert_eq!(
            c.counts(),
            CheckCounts {
                steps: 5,
                outside_boundaries_steps: 1,
                too_close_steps: 2,
                actuator_limit_steps: 1
            }
        );
        let verdict = c.counts().verdict();
        assert!(!verdict.passed);
        assert_eq!(verdict.errors.len(), 2);
        assert_eq!(verdict.warnings.len(), 1);
        assert!(
            verdict.warnings[0].contains("20.0 %"),
            "{}",
            verdict.warnings[0]
        );
        assert_eq!(
            verdict.message,
            "Your simulation will not run on the Robotarium."
        );
    }

    #[test]
    fn clean_run_passes() {
        let mut c = checker();
        for _ in 0..10 {
            c.check_step(&[[0.0, 0.0, 0.0], [1.0, 0.5, 1.0]], &[false, false]);
        }
        let v = c.counts().verdict();
        assert!(v.passed && v.warnings.is_empty());
    }
}
