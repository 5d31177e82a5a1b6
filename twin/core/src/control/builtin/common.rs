//! Parameter checks and command helpers shared by the built-in controllers.

use crate::control::ControllerParams;
use crate::model::RobotModel;
use crate::scene::SceneError;
use twin_control::mapping::{SiToUniGains, si_to_uni_dynamics_with_backwards_motion};
use twin_control::single_integrator::limit_norm;

/// `value` (or `default`), checked to be a finite number `> 0`; the error
/// points at `key` in the file.
pub(super) fn positive(
    params: &ControllerParams<'_>,
    key: &str,
    value: Option<f64>,
    default: f64,
) -> Result<f64, SceneError> {
    match value {
        None => Ok(default),
        Some(v) if v.is_finite() && v > 0.0 => Ok(v),
        Some(v) => {
            Err(params.error_at(key, format!("expected a number greater than 0, found {v}")))
        }
    }
}

/// `value` (or `default`), checked to be a finite number `>= 0`.
pub(super) fn non_negative(
    params: &ControllerParams<'_>,
    key: &str,
    value: Option<f64>,
    default: f64,
) -> Result<f64, SceneError> {
    match value {
        None => Ok(default),
        Some(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Some(v) => Err(params.error_at(
            key,
            format!("expected a number greater than or equal to 0, found {v}"),
        )),
    }
}

/// Checks that a per-robot list has one entry per robot.
pub(super) fn one_per_robot<T>(
    params: &ControllerParams<'_>,
    key: &str,
    list: &[T],
    what: &str,
) -> Result<(), SceneError> {
    let n = params.scene().robots.len();
    if list.len() == n {
        Ok(())
    } else {
        Err(params.error_at(
            key,
            format!("expected one {what} per robot ({n}), found {}", list.len()),
        ))
    }
}

/// Checks that every point is inside the arena.
pub(super) fn inside_arena(
    params: &ControllerParams<'_>,
    key: &str,
    points: &[[f64; 2]],
) -> Result<(), SceneError> {
    let arena = &params.scene().arena;
    match points
        .iter()
        .find(|p| !(p[0].is_finite() && p[1].is_finite() && arena.contains(**p)))
    {
        Some(p) => Err(params.error_at(key, format!("point {p:?} is outside the arena"))),
        None => Ok(()),
    }
}

/// Drives a robot's *centre* along the world velocity `u` (m/s): limited to
/// `max_speed_mps`, mapped with rps's si -> uni dynamics with backwards
/// motion (gain 1, angular limit pi), scaled to the wheel limits. Below
/// `deadband_mps` the robot stops: the mapping turns at full rate towards
/// any velocity however small, which near a goal only turns camera noise
/// into spinning.
pub(super) fn centre_velocity_command(
    model: &RobotModel,
    u: [f64; 2],
    theta_rad: f64,
    max_speed_mps: f64,
    deadband_mps: f64,
) -> [f64; 2] {
    if u[0].hypot(u[1]) < deadband_mps {
        return [0.0, 0.0];
    }
    let u = limit_norm(u, max_speed_mps);
    let c = si_to_uni_dynamics_with_backwards_motion(u, theta_rad, SiToUniGains::default());
    model.scale_to_wheel_limits(c)
}
