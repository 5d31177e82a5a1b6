//! The resolved scene: every default applied, every cross-field check done.

use std::ops::Range;
use std::path::PathBuf;

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::raw::{BarrierMode, BarrierProfile, BarrierSolver, RobotKind};
use crate::RobotId;
use crate::model::RobotModel;

/// Everything a run needs to know, validated.
#[derive(Debug, Clone, Serialize)]
pub struct Scene {
    /// Where the scene came from (`<string>` for in-memory scenes).
    pub file: PathBuf,
    /// The scene file's text, byte for byte (recorded with every run).
    #[serde(skip)]
    pub source: String,
    pub name: String,
    pub description: String,
    pub duration_s: f64,
    pub dt_s: f64,
    pub seed: u64,
    pub arena: Arena,
    pub obstacles: Vec<Obstacle>,
    /// The wireless chargers in the floor (`[[chargers]]`).
    pub chargers: Vec<Charger>,
    /// The robots' batteries (`[battery]`).
    pub battery: BatterySettings,
    pub model: RobotModel,
    pub robots: Vec<RobotSpec>,
    pub controller: ControllerSpec,
    pub safety: SafetySettings,
    pub noise: NoiseModel,
    pub damage: DamageThresholds,
    /// The communication graph (`[network]`): who each robot's neighbours are.
    pub network: Network,
    /// The emulated distance sensors (`[sensors]`).
    pub sensors: SensorSettings,
}

/// The arena: a rectangle `[x_min, x_max, y_min, y_max]` (m), optionally
/// walled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Arena {
    pub boundary: [f64; 4],
    /// Whether static walls stand on the boundary (robots bounce off them).
    pub walls: bool,
}

impl Arena {
    /// Whether a point lies inside the boundary (inclusive).
    #[must_use]
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let b = self.boundary;
        p[0] >= b[0] && p[0] <= b[1] && p[1] >= b[2] && p[1] <= b[3]
    }
}

/// A static obstacle (m).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Obstacle {
    /// A thin wall from `a` to `b`.
    Segment { a: [f64; 2], b: [f64; 2] },
    /// A closed polygon outline (its edges are walls).
    Polygon { points: Vec<[f64; 2]> },
    /// A post of radius `radius_m`.
    Point { p: [f64; 2], radius_m: f64 },
}

impl Obstacle {
    /// The obstacle's edges as segments (a post has none).
    #[must_use]
    pub fn edges(&self) -> Vec<[[f64; 2]; 2]> {
        match self {
            Obstacle::Segment { a, b } => vec![[*a, *b]],
            Obstacle::Polygon { points } => (0..points.len())
                .map(|i| [points[i], points[(i + 1) % points.len()]])
                .collect(),
            Obstacle::Point { .. } => Vec::new(),
        }
    }

    /// Distance (m) from `p` to the obstacle's surface.
    #[must_use]
    pub fn distance_m(&self, p: [f64; 2]) -> f64 {
        match self {
            Obstacle::Point { p: c, radius_m } => (dist(p, *c) - radius_m).max(0.0),
            _ => self
                .edges()
                .iter()
                .map(|e| segment_distance(p, e[0], e[1]))
                .fold(f64::INFINITY, f64::min),
        }
    }
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to the segment `a`-`b`.
pub(crate) fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1]])
}

/// A wireless (Qi) charging pad in the floor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Charger {
    /// Centre of the transmitter coil `[x_m, y_m]`.
    pub position: [f64; 2],
    /// Heading of a robot docked on it (rad): by default facing into the
    /// arena, away from the nearest boundary wall (as the testbed's charger
    /// slots face).
    pub heading_rad: f64,
    /// Alignment tolerance (m): a robot charges while its receiver coil (at
    /// its centre) is within this distance of the pad's centre.
    pub tolerance_m: f64,
    /// The pad's transmitter is faulty: a robot on it reports "charging
    /// failed" instead of charging.
    pub faulty: bool,
}

/// Default alignment tolerance of a charging pad (m).
pub const DEFAULT_CHARGER_TOLERANCE_M: f64 = 0.02;

impl Charger {
    /// Whether a robot centred at `p` couples with the pad.
    #[must_use]
    pub fn couples(&self, p: [f64; 2]) -> bool {
        dist(p, self.position) <= self.tolerance_m
    }

    /// The pad's docking pose `[x_m, y_m, heading_rad]`.
    #[must_use]
    pub fn pose(&self) -> [f64; 3] {
        [self.position[0], self.position[1], self.heading_rad]
    }
}

/// The robots' batteries: the firmware's 400 mAh LiPo model
/// (`firmware::battery`), drained by the motors, charged on the pads.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BatterySettings {
    /// Batteries are simulated (the default); off, virtual robots never run
    /// out and nothing charges.
    pub enabled: bool,
    /// State of charge of robots that do not give their own (`[[robots]] soc`).
    pub initial_soc: f64,
}

impl Default for BatterySettings {
    fn default() -> Self {
        Self {
            enabled: true,
            initial_soc: 1.0,
        }
    }
}

/// One robot of the scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotSpec {
    pub id: RobotId,
    pub kind: RobotKind,
    /// Initial pose `[x_m, y_m, theta_rad]`.
    pub pose: [f64; 3],
    /// ArUco marker id on its top plate (default: the robot id, or the id
    /// plus 4 from id 47 on, since 47-50 mark the arena).
    pub marker: u32,
    /// Its battery's state of charge at the start, in [0, 1].
    pub soc: f64,
}

/// Which controller runs, and where its parameters are in the file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerSpec {
    pub name: String,
    /// Byte range of the `[controller.<name>]` table in the source.
    #[serde(skip)]
    pub span: Range<usize>,
}

/// The `safety` section; unset numbers take the barrier profile's defaults.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetySettings {
    /// Barrier certificates on (the default) or bypassed.
    pub enabled: bool,
    pub profile: BarrierProfile,
    pub mode: BarrierMode,
    /// The centralized QP's solver (default the active set, clarabel its
    /// fallback; `clarabel`: clarabel alone).
    pub solver: BarrierSolver,
    pub safety_distance_m: Option<f64>,
    pub gain: Option<f64>,
    pub speed_limit_mps: Option<f64>,
    /// Distance of the projection point ahead of the axle (m); also used to
    /// map single-integrator commands to unicycle ones.
    pub projection_distance_m: f64,
    pub neighbour_radius_m: Option<f64>,
    /// The boundary the barriers keep robots in `[x_min, x_max, y_min, y_max]`.
    pub boundary: [f64; 4],
    /// Certify the robots' wheel limits too (default on), so the actuate
    /// stage's per-wheel clipping never changes a certified command.
    pub wheel_limits: bool,
}

/// Gaussian noise on the run (all standard deviations; zero means none).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseModel {
    /// Camera observation noise on `[x_m, y_m, theta_rad]`.
    pub observation_std: [f64; 3],
    /// Relative noise on the achieved `[v, omega]`, drawn every step: the
    /// robot achieves `v (1 + e)` with `e ~ N(0, std^2)` (wheel slip and
    /// stepper errors grow with speed; a stopped robot stays put).
    pub velocity_std_frac: [f64; 2],
    /// Per-run noise on the gap coefficients `alpha_1..3`.
    pub gap_std: [f64; 3],
    /// Noise on the initial positions (m).
    pub initial_position_std_m: f64,
    /// Noise on the initial headings (rad).
    pub initial_heading_std_rad: f64,
}

impl NoiseModel {
    /// The defaults stated in the README: a webcam tracker's millimetre
    /// errors, a few percent of speed noise, a few percent of gap variation.
    pub const DEFAULT: NoiseModel = NoiseModel {
        observation_std: [0.002, 0.002, 0.01],
        velocity_std_frac: [0.03, 0.03],
        gap_std: [0.02, 0.02, 0.02],
        initial_position_std_m: 0.005,
        initial_heading_std_rad: 0.02,
    };

    /// No noise at all.
    pub const NONE: NoiseModel = NoiseModel {
        observation_std: [0.0; 3],
        velocity_std_frac: [0.0; 2],
        gap_std: [0.0; 3],
        initial_position_std_m: 0.0,
        initial_heading_std_rad: 0.0,
    };
}

/// Damage thresholds of the safety scores.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DamageThresholds {
    /// `D_max` (J): the experiment's score is `S = 1 - D / D_max`.
    pub d_max_j: f64,
    /// `d_i,max` (J) per robot, in scene order: `s_i = 1 - D_i / d_i,max`.
    pub robot_d_max_j: Vec<f64>,
}

/// The communication graph of a scene (`[network]`); robots are named by
/// their index in scene order.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "graph")]
pub enum Network {
    /// No communication (the default).
    None,
    /// Every robot talks to every other one.
    Complete,
    /// Robot `i` talks to `i - 1` and `i + 1` (mod N).
    Cycle,
    /// Robot `i` talks to `i - 1` and `i + 1`.
    Line,
    /// Robots within `radius_m` of each other (observed centres), every step.
    DeltaDisk {
        /// The neighbourhood radius (m), inclusive.
        radius_m: f64,
    },
    /// A random connected graph (fixed for the run): a random spanning tree
    /// and `extra_edges` more, drawn from `seed`.
    Random {
        /// Edges beyond the spanning tree.
        extra_edges: usize,
        /// Seed of the graph's draws.
        seed: u64,
    },
    /// These undirected edges.
    Edges {
        /// Pairs of robot indices (scene order).
        edges: Vec<[usize; 2]>,
    },
}

/// The emulated distance sensors (`[sensors]`): rps V2's seven ray sensors
/// per robot, see [`crate::sensors`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorSettings {
    /// Whether the sensors are read (then `Observation::distances_m` has one
    /// row per robot; otherwise it is empty).
    pub enabled: bool,
    /// Largest distance a sensor reports (m).
    pub range_m: f64,
    /// Standard deviation of a reading, relative to the distance.
    pub error_frac: f64,
    /// Probability that a reading is lost (reported as no detection).
    pub dropout_prob: f64,
    /// Probability that a reading is replaced by a uniform draw in `[0, range]`.
    pub outlier_prob: f64,
}

impl SensorSettings {
    /// rps V2's constants: range 1.2 m, 3 % error, dropout 0.035, outliers
    /// 0.014; off.
    pub const RPS_V2: SensorSettings = SensorSettings {
        enabled: false,
        range_m: 1.2,
        error_frac: 0.03,
        dropout_prob: 0.035,
        outlier_prob: 0.014,
    };
}

impl Scene {
    /// The index (scene order) of the robot with id `id`.
    #[must_use]
    pub fn robot_index(&self, id: RobotId) -> Option<usize> {
        self.robots.iter().position(|r| r.id == id)
    }

    /// Number of steps the run takes: `duration_s / dt_s`, rounded.
    #[must_use]
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.dt_s).round().max(1.0) as u64
    }

    /// The generation of the testbed simulator whose checks and words the
    /// scene's verdict follows: V2 for the `gritsbot-x-v2` robot, v1
    /// otherwise.
    #[must_use]
    pub fn api_generation(&self) -> crate::checks::ApiGeneration {
        if self.model.profile == "gritsbot-x-v2" {
            crate::checks::ApiGeneration::V2
        } else {
            crate::checks::ApiGeneration::V1
        }
    }

    /// SHA-256 of the scene file's bytes, in hex: binds results (such as a
    /// verification) to the exact scene content.
    #[must_use]
    pub fn content_hash(&self) -> String {
        let digest = Sha256::digest(self.source.as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }
}
