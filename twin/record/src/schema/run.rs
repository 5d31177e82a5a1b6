//! The run-level messages: `twin.RunInfo` (what was run, once, at the
//! start) and `twin.RunEnd` (how it ended, once, at the end).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use twin_core::RobotId;
use twin_core::checks::{COLLISION_OFFSET_M, CheckSettings};
use twin_core::model::RobotModel;
use twin_core::pipeline::{EffectiveSafety, RunSummary, SafetyStage};
use twin_core::scene::{BarrierMode, BarrierProfile, Obstacle, RobotKind, Scene};

/// The log format this crate writes (the `format` of [`RunInfo`]).
pub const FORMAT: &str = "twin-log/1";

/// The scene file a run came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneRef {
    pub name: String,
    pub description: String,
    /// Where the file was (as given to `twin run`).
    pub file: String,
    /// SHA-256 of the file's bytes (hex), as in `summary.json`.
    pub sha256: String,
}

/// The arena rectangle `[x_min, x_max, y_min, y_max]` (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArenaInfo {
    pub boundary: [f64; 4],
    /// Whether static walls stand on the boundary.
    pub walls: bool,
}

/// A static obstacle (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum ObstacleInfo {
    /// A thin wall from `a` to `b`.
    Segment { a: [f64; 2], b: [f64; 2] },
    /// A closed polygon outline.
    Polygon { points: Vec<[f64; 2]> },
    /// A post of radius `radius_m` at `p`.
    Point { p: [f64; 2], radius_m: f64 },
}

impl ObstacleInfo {
    fn from_scene(o: &Obstacle) -> Self {
        match o {
            Obstacle::Segment { a, b } => Self::Segment { a: *a, b: *b },
            Obstacle::Polygon { points } => Self::Polygon {
                points: points.clone(),
            },
            Obstacle::Point { p, radius_m } => Self::Point {
                p: *p,
                radius_m: *radius_m,
            },
        }
    }
}

/// A wireless charging pad. Logs of twin 0.1 before pads had settings give
/// only the position `[x_m, y_m]`; those read with the defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "ChargerWire")]
pub struct ChargerInfo {
    /// Centre of the pad `[x_m, y_m]`.
    pub position: [f64; 2],
    /// Heading of a docked robot (rad).
    pub heading_rad: f64,
    /// Alignment tolerance (m).
    pub tolerance_m: f64,
    /// Faulty from the start.
    pub faulty: bool,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ChargerWire {
    Position([f64; 2]),
    Pad {
        position: [f64; 2],
        heading_rad: f64,
        tolerance_m: f64,
        #[serde(default)]
        faulty: bool,
    },
}

impl From<ChargerWire> for ChargerInfo {
    fn from(w: ChargerWire) -> Self {
        match w {
            ChargerWire::Position(position) => Self {
                position,
                heading_rad: 0.0,
                tolerance_m: twin_core::scene::DEFAULT_CHARGER_TOLERANCE_M,
                faulty: false,
            },
            ChargerWire::Pad {
                position,
                heading_rad,
                tolerance_m,
                faulty,
            } => Self {
                position,
                heading_rad,
                tolerance_m,
                faulty,
            },
        }
    }
}

/// The robots' batteries (absent when the run simulated none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatteryInfo {
    /// Capacity of each cell (mAh).
    pub capacity_mah: f64,
    /// State of charge of each robot at the start, scene order.
    pub initial_soc: Vec<f64>,
}

/// One robot of the run (scene order: index `i` in every per-step array).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotInfo {
    pub id: RobotId,
    pub kind: RobotKind,
    /// ArUco marker id on its top plate.
    pub marker: u32,
    /// Initial pose in the scene file `[x_m, y_m, theta_rad]` (before the
    /// run's initial-pose noise; the first step's true poses have it).
    pub pose: [f64; 3],
}

/// The robot model of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    pub profile: String,
    pub mass_kg: f64,
    pub diameter_m: f64,
    pub wheel_radius_m: f64,
    pub base_length_m: f64,
    pub max_wheel_speed_radps: f64,
    pub max_speed_mps: f64,
    pub max_angular_speed_radps: f64,
    /// This run's gap coefficients `alpha_1..3` (the scene's plus the run's
    /// gap noise).
    pub gap: [f64; 3],
}

/// The safety filter's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetyInfo {
    pub enabled: bool,
    pub profile: BarrierProfile,
    pub mode: BarrierMode,
    /// The scene's `safety.safety_distance_m`; absent when the barrier
    /// profile's default applies.
    pub safety_distance_m: Option<f64>,
    /// Distance of the projection point ahead of the axle (m).
    pub projection_distance_m: f64,
    /// The settings the run's filter used, defaults applied (absent with
    /// barriers off): what the video and rerun draw.
    #[serde(default)]
    pub effective: Option<EffectiveSafety>,
    /// The testbed's own settings, which filter the steps between
    /// experiments (a maintenance cycle's drive-in and return, the steps
    /// the end-of-run checks do not count).
    #[serde(default)]
    pub testbed: Option<EffectiveSafety>,
}

/// The end-of-run checks' thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChecksInfo {
    pub boundary: [f64; 4],
    /// Two robots are too close when their check points are nearer (m).
    pub too_close_m: f64,
    /// Forward offset of the check points from the centres (m).
    pub offset_m: f64,
}

/// Damage thresholds of the scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DamageInfo {
    /// `D_max` (J).
    pub d_max_j: f64,
    /// `d_i,max` (J), scene order.
    pub robot_d_max_j: Vec<f64>,
}

/// `twin.RunInfo`: everything about a run that does not change per step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// [`FORMAT`].
    pub format: String,
    /// Version of the twin that wrote the log.
    pub twin_version: String,
    pub scene: SceneRef,
    pub seed: u64,
    pub dt_s: f64,
    pub duration_s: f64,
    /// Steps the run was to take.
    pub steps: u64,
    pub arena: ArenaInfo,
    pub obstacles: Vec<ObstacleInfo>,
    /// Wireless chargers in the floor.
    pub chargers: Vec<ChargerInfo>,
    /// The robots' batteries (absent with batteries off, and in logs of
    /// runs without them).
    #[serde(default)]
    pub battery: Option<BatteryInfo>,
    pub robots: Vec<RobotInfo>,
    pub model: ModelInfo,
    pub safety: SafetyInfo,
    pub checks: ChecksInfo,
    pub damage: DamageInfo,
}

impl RunInfo {
    /// The run of `scene` with this run's robot `model` (see
    /// `Twin::model`) and `seed`.
    #[must_use]
    pub fn new(scene: &Scene, model: &RobotModel, seed: u64) -> Self {
        let checks = CheckSettings::for_scene(scene);
        Self {
            format: FORMAT.to_string(),
            twin_version: env!("CARGO_PKG_VERSION").to_string(),
            scene: SceneRef {
                name: scene.name.clone(),
                description: scene.description.clone(),
                file: scene.file.display().to_string(),
                sha256: scene.content_hash(),
            },
            seed,
            dt_s: scene.dt_s,
            duration_s: scene.duration_s,
            steps: scene.steps(),
            arena: ArenaInfo {
                boundary: scene.arena.boundary,
                walls: scene.arena.walls,
            },
            obstacles: scene
                .obstacles
                .iter()
                .map(ObstacleInfo::from_scene)
                .collect(),
            chargers: scene
                .chargers
                .iter()
                .map(|c| ChargerInfo {
                    position: c.position,
                    heading_rad: c.heading_rad,
                    tolerance_m: c.tolerance_m,
                    faulty: c.faulty,
                })
                .collect(),
            battery: scene.battery.enabled.then(|| BatteryInfo {
                capacity_mah: f64::from(firmware_capacity_mah()),
                initial_soc: scene.robots.iter().map(|r| r.soc).collect(),
            }),
            robots: scene
                .robots
                .iter()
                .map(|r| RobotInfo {
                    id: r.id,
                    kind: r.kind,
                    marker: r.marker,
                    pose: r.pose,
                })
                .collect(),
            model: ModelInfo {
                profile: model.profile.to_string(),
                mass_kg: model.mass_kg,
                diameter_m: model.diameter_m,
                wheel_radius_m: model.wheel_radius_m,
                base_length_m: model.base_length_m,
                max_wheel_speed_radps: model.max_wheel_speed_radps,
                max_speed_mps: model.max_speed_mps,
                max_angular_speed_radps: model.max_angular_speed_radps,
                gap: model.gap,
            },
            safety: SafetyInfo {
                enabled: scene.safety.enabled,
                profile: scene.safety.profile,
                mode: scene.safety.mode,
                safety_distance_m: scene.safety.safety_distance_m,
                projection_distance_m: scene.safety.projection_distance_m,
                // The filter the twin builds for this scene (its nominal
                // robot), so every reader draws the distance the run used.
                effective: SafetyStage::new(scene, &scene.model)
                    .ok()
                    .and_then(|s| s.effective().cloned()),
                testbed: SafetyStage::testbed(scene, &scene.model)
                    .ok()
                    .and_then(|s| s.effective().cloned()),
            },
            checks: ChecksInfo {
                boundary: checks.boundary,
                too_close_m: checks.too_close_m,
                offset_m: COLLISION_OFFSET_M,
            },
            damage: DamageInfo {
                d_max_j: scene.damage.d_max_j,
                robot_d_max_j: scene.damage.robot_d_max_j.clone(),
            },
        }
    }

    /// Number of robots.
    #[must_use]
    pub fn robot_count(&self) -> usize {
        self.robots.len()
    }

    /// `t_k` in nanoseconds: the log time of step `k`'s messages.
    #[must_use]
    pub fn step_time_ns(&self, step: u64) -> u64 {
        seconds_to_ns(step as f64 * self.dt_s)
    }
}

/// The cell's capacity, from the model the twin runs.
fn firmware_capacity_mah() -> f32 {
    twin_core::battery::CAPACITY_MAH
}

/// Simulated seconds to the log's nanoseconds (rounded).
#[must_use]
pub fn seconds_to_ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
}

/// One robot at the end of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotEnd {
    pub id: RobotId,
    /// `D_i` (J).
    pub damage_j: f64,
    /// `s_i`.
    pub safety_score: f64,
    pub modified_steps: u64,
    pub braked_steps: u64,
    pub mean_deviation_mps: f64,
    pub max_deviation_mps: f64,
    /// True pose after the last step `[x_m, y_m, theta_rad]`.
    pub final_pose: [f64; 3],
}

/// Steps with each kind of check violation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckCountsInfo {
    pub steps: u64,
    pub outside_boundaries_steps: u64,
    pub too_close_steps: u64,
    pub actuator_limit_steps: u64,
}

/// The checks' verdict, worded as the testbed's simulator does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerdictInfo {
    pub errors: Vec<String>,
    pub warnings: Vec<String>,
    pub passed: bool,
    pub message: String,
}

/// `twin.RunEnd`: the run's summary, without its wall-clock parts (those
/// are in `summary.json` and on `/twin/timing`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunEnd {
    pub steps: u64,
    pub sim_time_s: f64,
    /// `D` (J).
    pub damage_j: f64,
    /// `S`.
    pub safety_score: f64,
    pub may_run_without_barriers: bool,
    pub robots: Vec<RobotEnd>,
    pub min_pair_distance_m: Option<f64>,
    pub checks: CheckCountsInfo,
    pub verdict: VerdictInfo,
    /// Steps per safety-filter status.
    pub safety_status_steps: BTreeMap<String, u64>,
}

impl RunEnd {
    /// The deterministic part of `summary`.
    #[must_use]
    pub fn new(summary: &RunSummary) -> Self {
        let c = summary.checks;
        let v = &summary.verdict;
        Self {
            steps: summary.steps,
            sim_time_s: summary.sim_time_s,
            damage_j: summary.damage_j,
            safety_score: summary.safety_score,
            may_run_without_barriers: summary.may_run_without_barriers,
            robots: summary
                .robots
                .iter()
                .map(|r| RobotEnd {
                    id: r.id,
                    damage_j: r.damage_j,
                    safety_score: r.safety_score,
                    modified_steps: r.modified_steps,
                    braked_steps: r.braked_steps,
                    mean_deviation_mps: r.mean_deviation_mps,
                    max_deviation_mps: r.max_deviation_mps,
                    final_pose: r.final_pose,
                })
                .collect(),
            min_pair_distance_m: summary.min_pair_distance_m,
            checks: CheckCountsInfo {
                steps: c.steps,
                outside_boundaries_steps: c.outside_boundaries_steps,
                too_close_steps: c.too_close_steps,
                actuator_limit_steps: c.actuator_limit_steps,
            },
            verdict: VerdictInfo {
                errors: v.errors.clone(),
                warnings: v.warnings.clone(),
                passed: v.passed,
                message: v.message.clone(),
            },
            safety_status_steps: summary
                .safety
                .status_steps
                .iter()
                .map(|(s, k)| (s.name().to_owned(), *k))
                .collect(),
        }
    }
}
