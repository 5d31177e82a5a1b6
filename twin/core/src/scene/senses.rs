//! Resolving the `[network]` and `[sensors]` sections.
//!
//! ```toml
//! [network]
//! graph = "cycle"        # none | complete | cycle | line | delta_disk | random | edges
//! radius_m = 0.5         # delta_disk: the neighbourhood radius (required)
//! extra_edges = 2        # random: edges beyond a random spanning tree (default 0)
//! seed = 3               # random: the graph's seed (default: the scene's)
//! edges = [[0, 1]]       # edges: pairs of robot ids (required)
//!
//! [sensors]              # present: on (rps V2's seven distance sensors)
//! enabled = true
//! range_m = 1.2
//! error_frac = 0.03
//! dropout_prob = 0.035
//! outlier_prob = 0.014
//! ```

use std::path::Path;

use toml::Spanned;

use super::error::SceneError;
use super::raw::{GraphKind, RawNetwork, RawSensors};
use super::types::{Network, RobotSpec, SensorSettings};
use crate::RobotId;

/// The network of the scene; robots named by id in the file become indices.
pub(super) fn network(
    file: &Path,
    src: &str,
    raw: Option<&Spanned<RawNetwork>>,
    robots: &[RobotSpec],
    scene_seed: u64,
) -> Result<Network, SceneError> {
    let Some(raw) = raw else {
        return Ok(Network::None);
    };
    let err = |span: std::ops::Range<usize>, message: String| {
        SceneError::at(file, src, span, None, message)
    };
    let r = raw.get_ref();
    let kind = r.graph;
    let name = match kind {
        GraphKind::None => "none",
        GraphKind::Complete => "complete",
        GraphKind::Cycle => "cycle",
        GraphKind::Line => "line",
        GraphKind::DeltaDisk => "delta_disk",
        GraphKind::Random => "random",
        GraphKind::Edges => "edges",
    };
    // Fields that belong to another graph kind are mistakes, not no-ops.
    let misplaced = [
        (
            "radius_m",
            r.radius_m.as_ref().map(Spanned::span),
            GraphKind::DeltaDisk,
        ),
        (
            "extra_edges",
            r.extra_edges.as_ref().map(Spanned::span),
            GraphKind::Random,
        ),
        (
            "seed",
            r.seed.as_ref().map(Spanned::span),
            GraphKind::Random,
        ),
        (
            "edges",
            r.edges.as_ref().map(Spanned::span),
            GraphKind::Edges,
        ),
    ];
    for (field, span, owner) in misplaced {
        if let Some(span) = span
            && owner != kind
        {
            return Err(err(
                span,
                format!("`{field}` does not apply to a `{name}` graph"),
            ));
        }
    }
    let n = robots.len();
    let need = |min: usize| -> Result<(), SceneError> {
        if n < min {
            return Err(err(
                raw.span(),
                format!("a `{name}` graph needs at least {min} robots, the scene has {n}"),
            ));
        }
        Ok(())
    };
    Ok(match kind {
        GraphKind::None => Network::None,
        GraphKind::Complete => Network::Complete,
        GraphKind::Cycle => {
            need(3)?;
            Network::Cycle
        }
        GraphKind::Line => {
            need(2)?;
            Network::Line
        }
        GraphKind::DeltaDisk => match &r.radius_m {
            Some(radius) => Network::DeltaDisk {
                radius_m: radius.get_ref().0,
            },
            None => {
                return Err(err(
                    raw.span(),
                    "a `delta_disk` graph needs `radius_m`".into(),
                ));
            }
        },
        GraphKind::Random => Network::Random {
            extra_edges: r.extra_edges.as_ref().map_or(0, |e| *e.get_ref() as usize),
            seed: r.seed.as_ref().map_or(scene_seed, |s| *s.get_ref()),
        },
        GraphKind::Edges => {
            let Some(edges) = &r.edges else {
                return Err(err(raw.span(), "an `edges` graph needs `edges`".into()));
            };
            let index = |id: u32| robots.iter().position(|s| s.id == RobotId(id));
            let mut out = Vec::with_capacity(edges.get_ref().len());
            for [a, b] in edges.get_ref() {
                match (index(*a), index(*b)) {
                    (Some(i), Some(j)) if i != j => out.push([i, j]),
                    (Some(_), Some(_)) => {
                        return Err(err(
                            edges.span(),
                            format!("edge [{a}, {b}] joins a robot to itself"),
                        ));
                    }
                    _ => {
                        let missing = if index(*a).is_none() { a } else { b };
                        return Err(err(
                            edges.span(),
                            format!(
                                "edge [{a}, {b}] names robot {missing}, which is not in the scene"
                            ),
                        ));
                    }
                }
            }
            Network::Edges { edges: out }
        }
    })
}

/// The sensor settings: off without a `[sensors]` table, on with one
/// (unless `enabled = false`); rps V2's constants by default, and no
/// noise on the readings when `[noise] enabled = false` (unless set here).
pub(super) fn sensors(raw: Option<&RawSensors>, noise_enabled: bool) -> SensorSettings {
    let d = SensorSettings::RPS_V2;
    let Some(r) = raw else {
        return d;
    };
    let quiet = |v: f64| if noise_enabled { v } else { 0.0 };
    SensorSettings {
        enabled: r.enabled.unwrap_or(true),
        range_m: r.range_m.map_or(d.range_m, f64::from),
        error_frac: r.error_frac.map_or(quiet(d.error_frac), f64::from),
        dropout_prob: r.dropout_prob.map_or(quiet(d.dropout_prob), f64::from),
        outlier_prob: r.outlier_prob.map_or(quiet(d.outlier_prob), f64::from),
    }
}
