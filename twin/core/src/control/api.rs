//! What a controller sees and what it returns.

use crate::RobotId;
use crate::scene::Arena;

/// What a controller sees at one step.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Step index, from 0.
    pub step: u64,
    /// Simulated time at this step (s).
    pub time_s: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Robot ids, in scene order (the order of every per-robot slice).
    pub ids: &'a [RobotId],
    /// Observed poses `[x_m, y_m, theta_rad]`: what the overhead camera
    /// reports, with the scene's observation noise.
    pub poses: &'a [[f64; 3]],
    /// The arena.
    pub arena: &'a Arena,
    /// Each robot's neighbours in the communication graph (`[network]`):
    /// indices into the per-robot slices, sorted. Every set is empty when
    /// the scene has no network; a `delta_disk` graph is re-evaluated every
    /// step from the observed poses.
    pub neighbours: &'a [Vec<usize>],
    /// Each robot's seven distance-sensor readings (m; `NaN` where a sensor
    /// sees nothing in range or its reading dropped out), sensor layout in
    /// [`crate::sensors`]. Empty when the scene's `[sensors]` are off.
    pub distances_m: &'a [[f64; crate::sensors::DISTANCE_SENSORS]],
}

/// How a controller's commands are to be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandKind {
    /// `[v_mps, omega_radps]` per robot.
    Unicycle,
    /// `[u_x_mps, u_y_mps]` per robot: the velocity of the robot's projection
    /// point (the scene's `safety.projection_distance_m` ahead of the axle).
    SingleIntegrator,
}

/// One command per robot, in scene order.
#[derive(Debug, Clone, PartialEq)]
pub struct Commands {
    pub kind: CommandKind,
    pub values: Vec<[f64; 2]>,
}

impl Commands {
    /// Unicycle commands `[v_mps, omega_radps]`.
    #[must_use]
    pub fn unicycle(values: Vec<[f64; 2]>) -> Self {
        Self {
            kind: CommandKind::Unicycle,
            values,
        }
    }

    /// Single-integrator commands `[u_x_mps, u_y_mps]`.
    #[must_use]
    pub fn single_integrator(values: Vec<[f64; 2]>) -> Self {
        Self {
            kind: CommandKind::SingleIntegrator,
            values,
        }
    }
}

/// User code: turns each step's observation into commands for the robots.
///
/// Implement this for your own algorithm and register it in a
/// [`ControllerRegistry`](super::ControllerRegistry) under a name; a scene
/// then selects it with `[controller.<name>]`. A controller must return one
/// command per robot; a non-finite command brakes that robot and is
/// reported.
pub trait Controller: Send {
    /// The commands for this step.
    fn command(&mut self, observation: &Observation<'_>) -> Commands;
}
