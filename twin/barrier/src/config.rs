//! The filter's settings: a builder validated once, then a frozen [`BarrierConfig`].
//!
//! Defaults depend on the [`Profile`], the dynamics and whether a boundary is
//! set, as in the sources they copy:
//!
//! | profile, dynamics        | `D_s` (m) | gain  | speed limit (m/s) | projection `d` (m) |
//! |--------------------------|-----------|-------|-------------------|--------------------|
//! | rps, single integrator   | 0.15      | 100   | 0.2               | -                  |
//! | rps, unicycle            | 0.15      | 100   | 0.2               | 0.05               |
//! | rps, unicycle + boundary | 0.12      | 150   | 0.2               | 0.03               |
//! | paper, any               | 0.08      | 10    | 0.1               | 0.03               |
//!
//! The rps rows are the V2 functions `si_barrier_certificate(_with_boundary)`
//! and `uni_barrier_certificate(_with_boundary)`. The paper gives `D_s = 8 cm`
//! and a top speed of 0.1 m/s but no gain; `gamma = 10 1/s` is our choice: it
//! keeps `gamma dt <= 1` at `dt = 1/30 s`, which makes the linear barrier safe
//! for the Euler step too (see the crate docs). Set `D_s` to at least the
//! robot's diameter: the default is the paper's, for the paper's robot.

use crate::rows::SpeedSet;

pub use crate::builder::{BarrierConfigBuilder, ConfigError};

/// Which barrier rows to build: the paper's or the Python simulator's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// Pickem et al. 2017: `gamma h` on pair rows, `gamma (wall distance - D_s/2)`
    /// on boundary rows, box speed bound `|u_i|_inf <= alpha`.
    Paper,
    /// rps V2: `gamma h^3` on pair rows, `0.4 gamma (wall distance - D_s/2)^3`
    /// on boundary rows, 8-sided speed polygon with faces at `alpha cos(pi/8)`.
    Rps,
}

/// One QP for all robots (split into independent clusters) or one per robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The paper's centralized QP, solved with clarabel cluster by cluster.
    Centralized,
    /// Each robot solves a 2-variable QP over its neighbours, taking half of
    /// each pair row.
    Decentralized,
}

/// Robot model the commands are for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Dynamics {
    /// `x' = u`: states `[x_m, y_m]`, commands `[ux_mps, uy_mps]`.
    SingleIntegrator,
    /// `x' = v cos(theta), y' = v sin(theta), theta' = omega`: states
    /// `[x_m, y_m, theta_rad]`, commands `[v_mps, omega_radps]`. Certified
    /// through the point `projection_distance_m` ahead of the axle, with safety
    /// distance `D_s + 2 d` between those points (so axles stay `D_s` apart).
    Unicycle {
        /// Distance `d` of the projection point ahead of the axle.
        projection_distance_m: f64,
    },
}

/// Axis-aligned arena walls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boundary {
    /// Left wall.
    pub x_min_m: f64,
    /// Right wall.
    pub x_max_m: f64,
    /// Bottom wall.
    pub y_min_m: f64,
    /// Top wall.
    pub y_max_m: f64,
}

impl Boundary {
    /// From `[x_min, x_max, y_min, y_max]`, the rps `boundary_points` order.
    #[must_use]
    pub fn from_array(b: [f64; 4]) -> Self {
        Self {
            x_min_m: b[0],
            x_max_m: b[1],
            y_min_m: b[2],
            y_max_m: b[3],
        }
    }
}

/// A static obstacle from the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Obstacle {
    /// A disk (radius 0: a point).
    Point {
        /// Centre of the disk.
        centre_m: [f64; 2],
        /// Radius of the disk, `>= 0`.
        radius_m: f64,
    },
    /// A wall segment of zero thickness.
    Segment {
        /// One end.
        start_m: [f64; 2],
        /// The other end.
        end_m: [f64; 2],
    },
}

/// Differential-drive wheel limits for unicycles: `|v +- (l/2) omega| <= w`.
///
/// When set, the filter adds these four rows (linear in the projection-point
/// velocity for a fixed heading), so a wheel-speed clip downstream never
/// changes the certified command. Neither profile sets them (rps V2 clips
/// after its barrier and counts the steps as actuator-limit warnings).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveLimits {
    /// Distance between the wheels `l`.
    pub base_length_m: f64,
    /// Largest rim speed of a wheel, `w = r_wheel * omega_wheel_max`.
    pub wheel_speed_limit_mps: f64,
}

impl DriveLimits {
    /// The rps V2 robot: base 0.11 m, wheel 0.016 m at 12.5 rad/s.
    pub const RPS_V2: Self = Self {
        base_length_m: 0.11,
        wheel_speed_limit_mps: 0.2,
    };
}

/// Frozen, validated settings. Build with [`BarrierConfig::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct BarrierConfig {
    pub(crate) profile: Profile,
    pub(crate) mode: Mode,
    pub(crate) dynamics: Dynamics,
    pub(crate) safety_distance_m: f64,
    pub(crate) gain: f64,
    pub(crate) speed_limit_mps: f64,
    pub(crate) boundary: Option<Boundary>,
    pub(crate) obstacles: Vec<Obstacle>,
    pub(crate) pruning: bool,
    pub(crate) planar_singletons: bool,
    pub(crate) active_set: bool,
    pub(crate) interior_point: bool,
    pub(crate) neighbour_radius_m: f64,
    pub(crate) drive_limits: Option<DriveLimits>,
    /// Unicycles: the robot's gap `[a1, a2, a3]` (`[1, 1, 1]`: ideal).
    pub(crate) gap: [f64; 3],
    /// Unicycles: the zero-order-hold step the point map is exact for.
    pub(crate) step_s: Option<f64>,
    /// An infeasible QP is re-solved with its violated rows relaxed to
    /// "do not get closer" instead of braking (see [`BarrierConfigBuilder::relax_infeasible`]).
    pub(crate) relax_infeasible: bool,
    /// Violations up to this distance (m) count as on the boundary.
    pub(crate) state_resolution_m: f64,
    // Derived once.
    pub(crate) si_safety_distance_m: f64,
    pub(crate) speed_set: SpeedSet,
    pub(crate) prune_radius_m: f64,
}

impl BarrierConfig {
    /// Start from the defaults of `profile` (see the module docs).
    pub fn builder(profile: Profile) -> BarrierConfigBuilder {
        BarrierConfigBuilder::new(profile)
    }
    /// The profile.
    #[must_use]
    pub fn profile(&self) -> Profile {
        self.profile
    }
    /// Centralized or decentralized.
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// The robot model.
    #[must_use]
    pub fn dynamics(&self) -> Dynamics {
        self.dynamics
    }
    /// `D_s`: the smallest allowed distance between robot centres (axles).
    #[must_use]
    pub fn safety_distance_m(&self) -> f64 {
        self.safety_distance_m
    }
    /// The distance certified between the points the QP moves: `D_s` for
    /// single integrators, `D_s + 2 d` between projection points for unicycles.
    #[must_use]
    pub fn si_safety_distance_m(&self) -> f64 {
        self.si_safety_distance_m
    }
    /// `gamma`, in 1/s for the paper profile (the rps rows are cubic).
    #[must_use]
    pub fn gain(&self) -> f64 {
        self.gain
    }
    /// `alpha`: the box half-width (paper) or polygon vertex radius (rps).
    #[must_use]
    pub fn speed_limit_mps(&self) -> f64 {
        self.speed_limit_mps
    }
    /// Largest `|u_i|_2` the speed bound allows (`sqrt(2) alpha` or `alpha`).
    #[must_use]
    pub fn max_speed_norm_mps(&self) -> f64 {
        self.speed_set.max_norm_mps()
    }
    /// The walls, if any.
    #[must_use]
    pub fn boundary(&self) -> Option<Boundary> {
        self.boundary
    }
    /// The static obstacles, in scene order (their index names them).
    #[must_use]
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
    /// Whether provably inactive rows are dropped and the QP split into clusters.
    #[must_use]
    pub fn pruning(&self) -> bool {
        self.pruning
    }
    /// Whether clusters are solved with the dual active-set method (clarabel
    /// as its fallback) rather than with clarabel alone.
    #[must_use]
    pub fn active_set(&self) -> bool {
        self.active_set
    }
    /// Whether large clusters go to the interior-point method first.
    #[must_use]
    pub fn interior_point(&self) -> bool {
        self.interior_point
    }
    /// Decentralized neighbourhood radius (between the certified points).
    #[must_use]
    pub fn neighbour_radius_m(&self) -> f64 {
        self.neighbour_radius_m
    }
    /// `r*`: pairs farther apart than this can never have an active row.
    #[must_use]
    pub fn prune_radius_m(&self) -> f64 {
        self.prune_radius_m
    }
    /// Unicycle wheel limits, if enforced.
    #[must_use]
    pub fn drive_limits(&self) -> Option<DriveLimits> {
        self.drive_limits
    }
    /// Projection distance `d` (0 for single integrators).
    /// The command <-> point-velocity map of unicycles.
    pub(crate) fn motion(&self) -> crate::motion::UnicycleMotion {
        crate::motion::UnicycleMotion {
            d: self.projection_distance_m(),
            gap: self.gap,
            step_s: self.step_s,
        }
    }
    /// The unicycles' gap coefficients the map compensates (`[1, 1, 1]`: none).
    #[must_use]
    pub fn unicycle_gap(&self) -> [f64; 3] {
        self.gap
    }
    /// The step the unicycle map is exact for, if set.
    #[must_use]
    pub fn step_s(&self) -> Option<f64> {
        self.step_s
    }
    /// Whether infeasible QPs are relaxed instead of braking their robots.
    #[must_use]
    pub fn relax_infeasible(&self) -> bool {
        self.relax_infeasible
    }
    pub(crate) fn projection_distance_m(&self) -> f64 {
        match self.dynamics {
            Dynamics::SingleIntegrator => 0.0,
            Dynamics::Unicycle {
                projection_distance_m,
            } => projection_distance_m,
        }
    }
    /// Clearance between a certified point and an obstacle's surface:
    /// `D/2` like a wall for the paper, `D` like a robot for rps V2.
    pub(crate) fn obstacle_clearance_m(&self) -> f64 {
        match self.profile {
            Profile::Paper => 0.5 * self.si_safety_distance_m,
            Profile::Rps => self.si_safety_distance_m,
        }
    }
}
