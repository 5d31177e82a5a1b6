//! `twin barrier`: one JSON request in, one JSON response out, for users
//! debugging a controller. The CLI reads stdin, calls [`run_json`], prints
//! the result, and exits 2 with the error on stderr if it fails.
//!
//! Request fields: `profile` (`"paper"` | `"rps"`), `dynamics`
//! (`"single_integrator"` | `"unicycle"`), `states` (`[x, y]` or
//! `[x, y, theta]` each), `commands` (`[ux, uy]` or `[v, omega]` each),
//! `safety_distance`, `gain`, `speed_limit`, and optionally `boundary`
//! `[x_min, x_max, y_min, y_max]`, `projection_distance`, `mode`
//! (`"centralized"` default | `"decentralized"`) and `obstacles`
//! (`{"point": [x, y], "radius": r}` or `{"segment": [[x, y], [x, y]]}`).
//! Unknown fields are errors (they are usually typos).
//!
//! Response fields: `commands` (same shape), `status` (`"solved"`,
//! `"non_finite_input"`, `"infeasible"` or `"solver_failed"`), `modified`
//! (one bool per robot), `solve_time_s`, and for debugging `braked` (null or
//! the reason per robot), `deviation_mps` and `active_constraints`.

use serde::{Deserialize, Serialize};

use crate::config::{BarrierConfig, Boundary, ConfigError, Mode, Obstacle, Profile};
use crate::filter::SafetyFilter;
use crate::output::{ConstraintKind, Wall};

/// Why a request could not be answered; the message names the field.
#[derive(Debug, thiserror::Error)]
pub enum JsonError {
    /// Not JSON, or a field is missing, unknown or of the wrong type.
    #[error("invalid request: {0}")]
    Parse(#[from] serde_json::Error),
    /// A field has an unusable value.
    #[error("field `{field}`: {message}")]
    Field {
        /// The field, e.g. `states[3]`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum ProfileName {
    Paper,
    Rps,
}

#[derive(Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
enum DynamicsName {
    SingleIntegrator,
    Unicycle,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum ModeName {
    Centralized,
    Decentralized,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleIn {
    point: Option<[f64; 2]>,
    radius: Option<f64>,
    segment: Option<[[f64; 2]; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    profile: ProfileName,
    dynamics: DynamicsName,
    states: Vec<Vec<f64>>,
    commands: Vec<[f64; 2]>,
    safety_distance: f64,
    gain: f64,
    speed_limit: f64,
    boundary: Option<[f64; 4]>,
    projection_distance: Option<f64>,
    mode: Option<ModeName>,
    #[serde(default)]
    obstacles: Vec<ObstacleIn>,
}

#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum ActiveOut {
    Pair { i: usize, j: usize },
    Boundary { robot: usize, wall: &'static str },
    Obstacle { robot: usize, obstacle: usize },
    Speed { robot: usize },
    Drive { robot: usize },
}

#[derive(Serialize)]
struct Response {
    commands: Vec<[f64; 2]>,
    status: &'static str,
    modified: Vec<bool>,
    solve_time_s: f64,
    braked: Vec<Option<&'static str>>,
    deviation_mps: Vec<f64>,
    active_constraints: Vec<ActiveOut>,
}

fn field(field: impl Into<String>, message: impl Into<String>) -> JsonError {
    JsonError::Field {
        field: field.into(),
        message: message.into(),
    }
}

/// A [`ConfigError`] in the request's own field names.
fn config_error(e: ConfigError) -> JsonError {
    let name = |f: &str| {
        match f {
            "safety_distance_m" => "safety_distance",
            "speed_limit_mps" => "speed_limit",
            "projection_distance_m" => "projection_distance",
            other => other,
        }
        .to_string()
    };
    match e {
        ConfigError::NonFinite { field: f, .. } | ConfigError::NotPositive { field: f, .. } => {
            let message = e.to_string();
            let message = message
                .split_once(' ')
                .map_or(message.clone(), |(_, m)| m.to_string());
            field(name(f), message)
        }
        ConfigError::UnicycleOnly { field: f } => {
            field(name(f), "only applies to dynamics \"unicycle\"")
        }
        ConfigError::BoundaryTooSmall { .. } => field("boundary", e.to_string()),
        ConfigError::InvalidObstacle { index, reason } => {
            field(format!("obstacles[{index}]"), reason)
        }
        ConfigError::NeighbourRadiusTooSmall { .. } => field("mode", e.to_string()),
        // The JSON request has no octagon faces.
        ConfigError::OctagonNeedsRps => field("profile", e.to_string()),
    }
}

fn obstacle(k: usize, o: &ObstacleIn) -> Result<Obstacle, JsonError> {
    match (o.point, o.segment, o.radius) {
        (Some(centre_m), None, radius) => Ok(Obstacle::Point {
            centre_m,
            radius_m: radius.unwrap_or(0.0),
        }),
        (None, Some([start_m, end_m]), None) => Ok(Obstacle::Segment { start_m, end_m }),
        (None, Some(_), Some(_)) => {
            Err(field(format!("obstacles[{k}]"), "a segment has no radius"))
        }
        _ => Err(field(
            format!("obstacles[{k}]"),
            "give exactly one of `point` and `segment`",
        )),
    }
}

/// Answer one `twin barrier` request (see the module docs for the format).
///
/// # Errors
/// [`JsonError`] naming the field for malformed input.
pub fn run_json(input: &str) -> Result<String, JsonError> {
    let req: Request = serde_json::from_str(input)?;
    let unicycle = req.dynamics == DynamicsName::Unicycle;
    if req.states.len() != req.commands.len() {
        return Err(field(
            "commands",
            format!(
                "{} commands for {} states",
                req.commands.len(),
                req.states.len()
            ),
        ));
    }
    let mut poses = Vec::with_capacity(req.states.len());
    for (i, s) in req.states.iter().enumerate() {
        match (s.as_slice(), unicycle) {
            (&[x, y, theta], _) => poses.push([x, y, theta]),
            (&[x, y], false) => poses.push([x, y, 0.0]),
            (_, true) => {
                return Err(field(
                    format!("states[{i}]"),
                    "unicycle states are [x, y, theta]",
                ));
            }
            (_, false) => {
                return Err(field(
                    format!("states[{i}]"),
                    "single-integrator states are [x, y]",
                ));
            }
        }
    }
    let profile = match req.profile {
        ProfileName::Paper => Profile::Paper,
        ProfileName::Rps => Profile::Rps,
    };
    let mode = match req.mode {
        None | Some(ModeName::Centralized) => Mode::Centralized,
        Some(ModeName::Decentralized) => Mode::Decentralized,
    };
    let mut b = BarrierConfig::builder(profile)
        .mode(mode)
        .safety_distance_m(req.safety_distance)
        .gain(req.gain)
        .speed_limit_mps(req.speed_limit);
    if unicycle {
        b = b.unicycle();
    }
    if let Some(d) = req.projection_distance {
        b = b.projection_distance_m(d);
    }
    if let Some(bd) = req.boundary {
        b = b.boundary(Boundary::from_array(bd));
    }
    for (k, o) in req.obstacles.iter().enumerate() {
        b = b.obstacle(obstacle(k, o)?);
    }
    let mut filter = SafetyFilter::new(b.build().map_err(config_error)?);
    let out = filter
        .filter(&poses, &req.commands)
        .map_err(|e| field("states", e.to_string()))?;
    let wall = |w: Wall| match w {
        Wall::XMax => "x_max",
        Wall::XMin => "x_min",
        Wall::YMax => "y_max",
        Wall::YMin => "y_min",
    };
    let active_constraints = out
        .active
        .iter()
        .map(|a| match a.kind {
            ConstraintKind::Pair { i, j } => ActiveOut::Pair { i, j },
            ConstraintKind::Boundary { robot, wall: w } => ActiveOut::Boundary {
                robot,
                wall: wall(w),
            },
            ConstraintKind::Obstacle { robot, obstacle } => ActiveOut::Obstacle { robot, obstacle },
            ConstraintKind::Speed { robot } => ActiveOut::Speed { robot },
            ConstraintKind::Drive { robot } => ActiveOut::Drive { robot },
        })
        .collect();
    let resp = Response {
        commands: out.commands.clone(),
        status: out.status.name(),
        modified: out.modified.clone(),
        solve_time_s: out.stats.timings.total_s,
        braked: out.braked.iter().map(|b| b.map(|r| r.name())).collect(),
        deviation_mps: out.deviation_mps.clone(),
        active_constraints,
    };
    Ok(serde_json::to_string(&resp)?)
}
