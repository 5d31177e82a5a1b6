//! The scene file format, exactly as written in TOML.
//!
//! Every table denies unknown fields, and numbers are range-checked while
//! they are read, so mistakes are reported where they are. Defaults and
//! cross-field checks are applied when this is resolved into a
//! [`Scene`](super::Scene).

use serde::{Deserialize, Serialize};
use toml::Spanned;

use super::values::{Finite, Fraction, GapCoefficient, NonNegative, Point, Positive};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub name: Option<String>,
    pub description: Option<String>,
    pub duration_s: Option<Positive>,
    pub dt_s: Option<Positive>,
    pub seed: Option<u64>,
    #[serde(default)]
    pub arena: RawArena,
    #[serde(default)]
    pub obstacles: Vec<Spanned<RawObstacle>>,
    #[serde(default)]
    pub chargers: Vec<RawCharger>,
    #[serde(default)]
    pub model: RawModel,
    pub robots: Option<Spanned<Vec<RawRobot>>>,
    pub controller: Option<Spanned<toml::Table>>,
    #[serde(default)]
    pub safety: RawSafety,
    #[serde(default)]
    pub noise: RawNoise,
    #[serde(default)]
    pub damage: RawDamage,
    pub network: Option<Spanned<RawNetwork>>,
    pub sensors: Option<RawSensors>,
    #[serde(default)]
    pub battery: RawBattery,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawArena {
    pub boundary: Option<Spanned<[Finite; 4]>>,
    pub walls: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawObstacle {
    pub segment: Option<[Point; 2]>,
    pub polygon: Option<Vec<Point>>,
    pub point: Option<Point>,
    pub radius_m: Option<Positive>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCharger {
    pub position: Point,
    pub heading_rad: Option<Finite>,
    pub tolerance_m: Option<Positive>,
    pub faulty: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBattery {
    pub enabled: Option<bool>,
    pub initial_soc: Option<Fraction>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
pub enum ProfileName {
    #[serde(rename = "gritsbot")]
    Gritsbot,
    #[default]
    #[serde(rename = "gritsbot-x")]
    GritsbotX,
    #[serde(rename = "gritsbot-x-v2")]
    GritsbotXV2,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    pub profile: Option<ProfileName>,
    pub gap: Option<[GapCoefficient; 3]>,
    pub mass_kg: Option<Positive>,
    pub diameter_m: Option<Positive>,
    pub wheel_radius_m: Option<Positive>,
    pub base_length_m: Option<Positive>,
    pub max_wheel_speed_radps: Option<Positive>,
    pub max_speed_mps: Option<Positive>,
    pub max_angular_speed_radps: Option<Positive>,
    pub max_accel_mps2: Option<Positive>,
    pub max_angular_accel_radps2: Option<Positive>,
    pub restitution: Option<Fraction>,
    pub friction: Option<NonNegative>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    #[default]
    Virtual,
    Physical,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    pub id: Spanned<u32>,
    #[serde(default)]
    pub kind: RobotKind,
    pub pose: Spanned<[Finite; 3]>,
    pub marker: Option<Spanned<u32>>,
    pub d_max_j: Option<Positive>,
    pub soc: Option<Fraction>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BarrierProfile {
    #[default]
    Paper,
    Rps,
}

#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BarrierMode {
    #[default]
    Centralized,
    Decentralized,
}

/// How the centralized barrier QP is solved.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum BarrierSolver {
    /// The exact dual active-set method, clarabel where it gives up.
    #[default]
    ActiveSet,
    /// Clarabel alone (the cross-check and the benches' baseline).
    Clarabel,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSafety {
    pub enabled: Option<bool>,
    pub profile: Option<BarrierProfile>,
    pub mode: Option<BarrierMode>,
    pub solver: Option<BarrierSolver>,
    pub safety_distance_m: Option<Positive>,
    pub gain: Option<Positive>,
    pub speed_limit_mps: Option<Positive>,
    pub projection_distance_m: Option<Positive>,
    pub neighbour_radius_m: Option<Positive>,
    pub boundary: Option<Spanned<[Finite; 4]>>,
    pub wheel_limits: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNoise {
    pub enabled: Option<bool>,
    pub observation_std: Option<[NonNegative; 3]>,
    pub velocity_std_frac: Option<[NonNegative; 2]>,
    pub gap_std: Option<[NonNegative; 3]>,
    pub initial_position_std_m: Option<NonNegative>,
    pub initial_heading_std_rad: Option<NonNegative>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDamage {
    pub d_max_j: Option<Positive>,
    pub robot_d_max_j: Option<Positive>,
}

/// The kinds of communication graph of `[network] graph`.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GraphKind {
    /// No communication: every robot's neighbour set is empty.
    #[default]
    None,
    Complete,
    Cycle,
    Line,
    /// Robots within `radius_m` of each other, re-evaluated every step.
    DeltaDisk,
    /// A random connected graph: a random spanning tree plus `extra_edges`.
    Random,
    /// The listed `edges` (pairs of robot ids).
    Edges,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNetwork {
    pub graph: GraphKind,
    pub radius_m: Option<Spanned<Positive>>,
    pub extra_edges: Option<Spanned<u32>>,
    pub seed: Option<Spanned<u64>>,
    pub edges: Option<Spanned<Vec<[u32; 2]>>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensors {
    pub enabled: Option<bool>,
    pub range_m: Option<Positive>,
    pub error_frac: Option<NonNegative>,
    pub dropout_prob: Option<Fraction>,
    pub outlier_prob: Option<Fraction>,
}
