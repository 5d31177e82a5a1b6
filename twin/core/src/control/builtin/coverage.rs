//! `coverage`: Lloyd's coverage control on a density drawn in the scene.
//!
//! ```toml
//! [controller.coverage]
//! density_region_m = [-0.6, 0.6, -0.85, 0.85]   # where the drawing lies
//! density_image = [                             # top row first
//!   "######  ",
//!   "##   ## ",
//! ]
//! ink = 1.0             # optional: weight of a drawn pixel
//! background = 0.05     # optional: weight of a blank one (space or '.')
//! subdivisions = 4      # optional: grid cells per pixel side
//! gain = 1.0            # optional: k (1/s)
//! max_speed_mps = 0.1   # optional
//! ```
//!
//! Each robot computes its Voronoi cell in the region under the density
//! ([`Density::voronoi`]) and drives its centre towards the cell's centroid,
//! `u_i = k (c_i - p_i)` ([`lloyd_velocity`]), with rps's si -> uni
//! dynamics. This decreases the coverage cost `H = integral min_i |q -
//! p_i|^2 phi(q) dq` until the robots settle in a centroidal Voronoi
//! configuration.

use serde::Deserialize;

use super::common::{centre_velocity_command, non_negative, positive};
use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::model::RobotModel;
use crate::scene::SceneError;
use twin_control::coverage::{Density, lloyd_velocity};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    density_region_m: [f64; 4],
    density_image: Vec<String>,
    ink: Option<f64>,
    background: Option<f64>,
    subdivisions: Option<usize>,
    gain: Option<f64>,
    max_speed_mps: Option<f64>,
}

struct Coverage {
    model: RobotModel,
    density: Density,
    gain: f64,
    max_speed_mps: f64,
}

fn density(params: &ControllerParams<'_>, p: &Params) -> Result<Density, SceneError> {
    let ink = non_negative(params, "ink", p.ink, 1.0)?;
    let background = non_negative(params, "background", p.background, 0.05)?;
    let subdivisions = p.subdivisions.unwrap_or(4);
    if !(1..=64).contains(&subdivisions) {
        return Err(params.error_at("subdivisions", "expected a whole number from 1 to 64"));
    }
    Density::from_text_image(
        &p.density_image,
        p.density_region_m,
        ink,
        background,
        subdivisions,
    )
    .map_err(|e| {
        let key = match e {
            twin_control::coverage::DensityError::BadImage(_) => "density_image",
            twin_control::coverage::DensityError::BadValues => "density_region_m",
        };
        params.error_at(key, e.to_string())
    })
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let scene = params.scene();
    Ok(Box::new(Coverage {
        model: scene.model.clone(),
        density: density(params, &p)?,
        gain: positive(params, "gain", p.gain, 1.0)?,
        max_speed_mps: positive(params, "max_speed_mps", p.max_speed_mps, 0.1)?,
    }))
}

impl Controller for Coverage {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let positions: Vec<[f64; 2]> = obs.poses.iter().map(|p| [p[0], p[1]]).collect();
        let cells = self.density.voronoi(&positions);
        let values = obs
            .poses
            .iter()
            .zip(&cells.centroids_m)
            .map(|(pose, c)| {
                let u = lloyd_velocity([pose[0], pose[1]], *c, self.gain);
                centre_velocity_command(&self.model, u, pose[2], self.max_speed_mps, 0.003)
            })
            .collect();
        Commands::unicycle(values)
    }
}
