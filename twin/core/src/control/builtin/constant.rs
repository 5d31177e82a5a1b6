//! `constant`: fixed commands, for experiments on the plant itself.
//!
//! ```toml
//! [controller.constant]
//! commands = [[0.1, 0.0], [-0.1, 0.0]]   # [v_mps, omega_radps] per robot
//! until_s = 3.0                          # optional: zero afterwards
//! ```

use serde::Deserialize;

use crate::control::{Commands, Controller, ControllerParams, Observation};
use crate::scene::SceneError;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    commands: Vec<[f64; 2]>,
    until_s: Option<f64>,
}

struct Constant {
    commands: Vec<[f64; 2]>,
    until_s: f64,
}

pub(super) fn build(params: &ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> {
    let p: Params = params.parse()?;
    let n = params.scene().robots.len();
    if p.commands.len() != n {
        return Err(params.error_at(
            "commands",
            format!(
                "expected one command per robot ({n}), found {}",
                p.commands.len()
            ),
        ));
    }
    if p.commands.iter().flatten().any(|v| !v.is_finite()) {
        return Err(params.error_at("commands", "commands must be finite numbers"));
    }
    Ok(Box::new(Constant {
        commands: p.commands,
        until_s: p.until_s.unwrap_or(f64::INFINITY),
    }))
}

impl Controller for Constant {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        if obs.time_s < self.until_s - 1e-9 {
            Commands::unicycle(self.commands.clone())
        } else {
            Commands::unicycle(vec![[0.0, 0.0]; self.commands.len()])
        }
    }
}
