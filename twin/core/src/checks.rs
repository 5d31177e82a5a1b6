//! The testbed simulator's end-of-run checks, counted and worded as each
//! generation of its Python simulator (`rps`) counts and words them.
//!
//! Every checked step looks at the poses the step starts from (both
//! generations validate before they integrate) and the commands of the
//! step:
//! - **outside boundaries**: a robot's centre outside the arena boundary.
//!   V2 counts steps with any robot outside; v1 counts steps per robot and
//!   reports the largest count.
//! - **too close**: two robots whose points `offset_m` ahead of their
//!   centres are within `too_close_m` (the simulator's 0.025 m and 0.135 m
//!   for its 0.11 m robots; `too_close_m` is the diameter plus 0.025 m).
//!   V2 counts one per colliding pair per step; v1 counts, per robot, its
//!   collisions, and reports the largest count. The twin's own summary also
//!   keeps the steps with any such pair.
//! - **actuator limits**: a step in which any robot's command asks a wheel
//!   for more than its maximum speed (both generations).
//!
//! The twin's arena has walls on the boundary, so a robot's centre never
//! leaves it: a robot driving into a wall stops with its centre a radius
//! inside. The simulator has no walls, and its robot would drive on. So
//! the boundary check looks at where the centre would be: [`WallPush`]
//! adds up how far each robot pressing into a wall has been commanded to
//! go through it, and the check sees the centre moved out by that much.
//!
//! Boundary and collision counts are hard errors (the experiment "will NOT
//! run on the Robotarium"), actuator limits a warning. [`CheckCounts::text`]
//! gives the verdict in the words of V2's `debug()` or v1's
//! `call_at_scripts_end()`.

use serde::{Deserialize, Serialize};

use crate::proximity::Sweep;
use crate::scene::Scene;

/// Forward offset of the collision-check point (m), as the testbed.
pub const COLLISION_OFFSET_M: f64 = 0.025;

/// A generation of the testbed simulator's Python API.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ApiGeneration {
    /// The classic API (`call_at_scripts_end`, GRITSBot X constants).
    V1,
    /// The current API (`debug`, base length 0.11 m).
    #[default]
    V2,
}

impl ApiGeneration {
    /// `v1` or `v2`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ApiGeneration::V1 => "v1",
            ApiGeneration::V2 => "v2",
        }
    }
}

impl std::fmt::Display for ApiGeneration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ApiGeneration {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "v1" | "1" => Ok(ApiGeneration::V1),
            "v2" | "2" => Ok(ApiGeneration::V2),
            other => Err(format!("expected `v1` or `v2`, not `{other}`")),
        }
    }
}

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

/// What the checks counted over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckCounts {
    /// Steps taken, checked or not (the simulator's iterations).
    pub iterations: u64,
    /// Steps checked (the simulator does not check its drive-in phase).
    pub steps: u64,
    /// Steps with a robot outside the boundaries (V2's count).
    pub outside_boundaries_steps: u64,
    /// Steps with a pair too close.
    pub too_close_steps: u64,
    /// Pairs too close, summed over the steps (V2's count).
    pub too_close_pairs: u64,
    /// Steps with a command over a wheel limit (both generations' count).
    pub actuator_limit_steps: u64,
    /// The most steps any one robot spent outside the boundaries (v1's count).
    pub outside_boundaries_robot_max: u64,
    /// The most collisions any one robot was in, summed over the steps (v1's
    /// count: one per pair it belongs to per step).
    pub too_close_robot_max: u64,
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
    /// The API generation whose words these are.
    pub api: ApiGeneration,
    /// Hard errors: any one means the experiment will not run.
    pub errors: Vec<String>,
    pub warnings: Vec<String>,
    /// True when there are no errors.
    pub passed: bool,
    /// The one-line conclusion.
    pub message: String,
    /// Everything `debug()` (V2) or `call_at_scripts_end()` (v1) prints,
    /// line for line.
    pub text: String,
}

impl CheckCounts {
    /// Adds another count (e.g. of another Monte Carlo run); per-robot
    /// maxima add up as the sum of the runs' maxima.
    pub fn add(&mut self, other: &CheckCounts) {
        self.iterations += other.iterations;
        self.steps += other.steps;
        self.outside_boundaries_steps += other.outside_boundaries_steps;
        self.too_close_steps += other.too_close_steps;
        self.too_close_pairs += other.too_close_pairs;
        self.actuator_limit_steps += other.actuator_limit_steps;
        self.outside_boundaries_robot_max += other.outside_boundaries_robot_max;
        self.too_close_robot_max += other.too_close_robot_max;
    }

    /// The hard-error counts of `api`: (outside boundaries, too close).
    #[must_use]
    pub fn error_counts(&self, api: ApiGeneration) -> (u64, u64) {
        match api {
            ApiGeneration::V2 => (self.outside_boundaries_steps, self.too_close_pairs),
            ApiGeneration::V1 => (self.outside_boundaries_robot_max, self.too_close_robot_max),
        }
    }

    /// The verdict of these counts in `api`'s words; `dt_s` is the time
    /// step (the simulator's elapsed time is iterations times it).
    #[must_use]
    pub fn verdict(&self, api: ApiGeneration, dt_s: f64) -> CheckVerdict {
        match api {
            ApiGeneration::V2 => self.verdict_v2(dt_s),
            ApiGeneration::V1 => self.verdict_v1(dt_s),
        }
    }

    fn verdict_v2(&self, dt_s: f64) -> CheckVerdict {
        let (outside, close) = self.error_counts(ApiGeneration::V2);
        let actuator = self.actuator_limit_steps;
        let elapsed = self.iterations as f64 * dt_s;
        let mut text =
            format!("Your simulation took approximately {elapsed:.2} real seconds to execute.\n\n");
        let mut errors = Vec::new();
        let mut warnings = Vec::new();
        let message;
        if outside + close == 0 {
            if actuator == 0 {
                message = "No errors or warnings in your simulation!  Your script will run on the Robotarium!";
                text.push_str(message);
                text.push_str("\n\n");
            } else {
                message = "No hard errors detected, your script will run on the Robotarium!";
                let pct = 100.0 * actuator as f64 / self.iterations.max(1) as f64;
                let warning = format!(
                    "WARNING: {actuator} out of {} (~{pct:.0}%) timesteps had velocity command(s) exceed actuator limits.",
                    self.iterations
                );
                text.push_str(message);
                text.push_str("\n\n");
                text.push_str(&warning);
                text.push_str(
                    "\n         A large percentage of exceeded actuator commands will cause noticeable\n         differences between this simulation and the physical Robotarium.\n",
                );
                warnings.push(warning);
            }
        } else {
            message = "Errors detected, your script will NOT run on the Robotarium!";
            text.push_str(message);
            text.push_str("\n\nErrors:\n");
            if close > 0 {
                errors.push(format!(
                    "Simulation had {close} time steps where robots were too close (potential collision)."
                ));
            }
            if outside > 0 {
                errors.push(format!(
                    "Simulation had {outside} time steps where robots were outside boundaries."
                ));
            }
            for e in &errors {
                text.push_str("\t ");
                text.push_str(e);
                text.push('\n');
            }
            text.push_str(
                "\nPlease fix the noted errors in your simulation; otherwise, your experiment will be rejected.\n",
            );
        }
        CheckVerdict {
            api: ApiGeneration::V2,
            passed: errors.is_empty(),
            errors,
            warnings,
            message: message.to_string(),
            text,
        }
    }

    fn verdict_v1(&self, dt_s: f64) -> CheckVerdict {
        let (outside, close) = self.error_counts(ApiGeneration::V1);
        let actuator = self.actuator_limit_steps;
        let seconds = (self.iterations as f64 * dt_s).ceil();
        let mut text = format!(
            "##### DEBUG OUTPUT #####\nYour simulation will take approximately {seconds} real seconds when deployed on the Robotarium. \n\n"
        );
        let mut errors = Vec::new();
        let mut warnings = Vec::new();
        if outside > 0 {
            errors.push(format!(
                "Simulation had {outside} iteration(s) robots were outside the boundaries."
            ));
            text.push_str(&format!("\t {}\n\n", errors[errors.len() - 1]));
        }
        if close > 0 {
            errors.push(format!(
                "Simulation had {close} iteration(s) where robots collided."
            ));
            text.push_str(&format!("\t {}\n\n", errors[errors.len() - 1]));
        }
        if actuator > 0 {
            let w = format!(
                "Simulation had {actuator} iteration(s) where the actuator limits of at least one robot were exceeded and thresholded to their maximum rotational velocity."
            );
            text.push_str(&format!("\t {w}\n"));
            warnings.push(w);
        }
        let passed = errors.is_empty();
        let message = if outside + close + actuator == 0 {
            let m = "No errors in your simulation! Acceptance of your experiment is likely!";
            text.push_str(m);
            text.push('\n');
            m
        } else if passed {
            "No errors besides actuator limits: acceptance of your experiment is likely."
        } else {
            "Errors detected: your experiment is likely to be rejected."
        };
        CheckVerdict {
            api: ApiGeneration::V1,
            errors,
            warnings,
            passed,
            message: message.to_string(),
            text,
        }
    }
}

/// How far each robot pressing into a boundary wall has been commanded to
/// drive through it since it touched it: its centre as the simulator, which
/// has no walls, would have it.
#[derive(Debug, Clone, Default)]
pub struct WallPush {
    /// Per robot: the wall's outward normal and the distance pushed (m).
    pushed: Vec<([f64; 2], f64)>,
}

impl WallPush {
    /// Updates after a step of `dt_s`: `walls[i]` is the outward normal of a
    /// boundary wall robot `i` touched in it (none: the robot left the
    /// walls, its count starts again), `poses` the poses the step started
    /// from and `applied` the executed commands `[v, omega]`.
    pub fn update(
        &mut self,
        walls: &[Option<[f64; 2]>],
        poses: &[[f64; 3]],
        applied: &[[f64; 2]],
        dt_s: f64,
    ) {
        self.pushed.resize(walls.len(), ([0.0; 2], 0.0));
        for (i, wall) in walls.iter().enumerate() {
            let Some(n) = wall else {
                self.pushed[i].1 = 0.0;
                continue;
            };
            let (s, c) = poses[i][2].sin_cos();
            let out = applied[i][0] * (c * n[0] + s * n[1]);
            let (normal, d) = &mut self.pushed[i];
            if *normal != *n {
                *normal = *n;
                *d = 0.0;
            }
            *d = (*d + dt_s * out).max(0.0);
        }
    }

    /// `poses` with each centre moved out through its wall by the distance
    /// pushed.
    #[must_use]
    pub fn apply(&self, poses: &[[f64; 3]]) -> Vec<[f64; 3]> {
        poses
            .iter()
            .enumerate()
            .map(|(i, p)| match self.pushed.get(i) {
                Some((n, d)) if *d > 0.0 => [p[0] + d * n[0], p[1] + d * n[1], p[2]],
                _ => *p,
            })
            .collect()
    }
}

/// Runs the checks step by step.
#[derive(Debug, Clone)]
pub struct Checker {
    settings: CheckSettings,
    counts: CheckCounts,
    sweep: Sweep,
    points: Vec<[f64; 2]>,
    pairs: Vec<(usize, usize)>,
    /// Per robot: steps outside the boundaries, and collisions.
    outside_per_robot: Vec<u64>,
    close_per_robot: Vec<u64>,
}

impl Checker {
    #[must_use]
    pub fn new(settings: CheckSettings) -> Self {
        Self {
            settings,
            counts: CheckCounts::default(),
            sweep: Sweep::default(),
            points: Vec::new(),
            pairs: Vec::new(),
            outside_per_robot: Vec::new(),
            close_per_robot: Vec::new(),
        }
    }

    /// Counts a step that is not checked (the drive-in phase).
    pub fn skip_step(&mut self) {
        self.counts.iterations += 1;
    }

    /// Checks one step: the poses `[x, y, theta]` it starts from and
    /// whether each robot's command exceeded its wheel limits.
    pub fn check_step(&mut self, poses: &[[f64; 3]], actuator_exceeded: &[bool]) -> StepViolations {
        let n = poses.len();
        self.outside_per_robot.resize(n, 0);
        self.close_per_robot.resize(n, 0);
        let b = self.settings.boundary;
        let mut outside_boundaries = false;
        for (p, count) in poses.iter().zip(&mut self.outside_per_robot) {
            if p[0] < b[0] || p[0] > b[1] || p[1] < b[2] || p[1] > b[3] {
                outside_boundaries = true;
                *count += 1;
            }
        }
        let off = self.settings.offset_m;
        self.points.clear();
        self.points.extend(
            poses
                .iter()
                .map(|p| [p[0] + off * p[2].cos(), p[1] + off * p[2].sin()]),
        );
        self.sweep
            .pairs_within(&self.points, self.settings.too_close_m, &mut self.pairs);
        for &(i, j) in &self.pairs {
            self.close_per_robot[i] += 1;
            self.close_per_robot[j] += 1;
        }
        let too_close = !self.pairs.is_empty();
        let actuator_limit = actuator_exceeded.iter().any(|a| *a);
        let c = &mut self.counts;
        c.iterations += 1;
        c.steps += 1;
        c.outside_boundaries_steps += u64::from(outside_boundaries);
        c.too_close_steps += u64::from(too_close);
        c.too_close_pairs += self.pairs.len() as u64;
        c.actuator_limit_steps += u64::from(actuator_limit);
        c.outside_boundaries_robot_max = self.outside_per_robot.iter().copied().max().unwrap_or(0);
        c.too_close_robot_max = self.close_per_robot.iter().copied().max().unwrap_or(0);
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
mod tests;
