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

use crate::rows::{self, SpeedSet};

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

/// An invalid setting, found by [`BarrierConfigBuilder::build`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A number that must be finite is not.
    #[error("`{field}` must be finite, got {value}")]
    NonFinite {
        /// The setting.
        field: &'static str,
        /// What was given.
        value: f64,
    },
    /// A number that must be positive is not.
    #[error("`{field}` must be positive, got {value}")]
    NotPositive {
        /// The setting.
        field: &'static str,
        /// What was given.
        value: f64,
    },
    /// The boundary leaves no room for a robot on one axis.
    #[error(
        "boundary {axis} range [{min_m}, {max_m}] m must be wider than the safety distance {safety_distance_m} m"
    )]
    BoundaryTooSmall {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// Lower wall.
        min_m: f64,
        /// Upper wall.
        max_m: f64,
        /// The certified safety distance (`D_s + 2 d` for unicycles).
        safety_distance_m: f64,
    },
    /// An obstacle with non-finite coordinates or a negative radius.
    #[error("obstacle {index}: {reason}")]
    InvalidObstacle {
        /// Position in the obstacle list.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// The decentralized neighbour radius does not exceed the safety distance.
    #[error("neighbour radius {radius_m} m must exceed the safety distance {safety_distance_m} m")]
    NeighbourRadiusTooSmall {
        /// What was given.
        radius_m: f64,
        /// The certified safety distance (`D_s + 2 d` for unicycles).
        safety_distance_m: f64,
    },
    /// A projection distance or drive limits were given for single integrators.
    #[error("`{field}` only applies to unicycle dynamics")]
    UnicycleOnly {
        /// The setting.
        field: &'static str,
    },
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
    pub(crate) neighbour_radius_m: f64,
    pub(crate) drive_limits: Option<DriveLimits>,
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

/// Consuming builder for [`BarrierConfig`]; unset values take the defaults.
#[derive(Clone, Debug)]
#[must_use]
pub struct BarrierConfigBuilder {
    profile: Profile,
    mode: Mode,
    unicycle: bool,
    projection_distance_m: Option<f64>,
    safety_distance_m: Option<f64>,
    gain: Option<f64>,
    speed_limit_mps: Option<f64>,
    boundary: Option<Boundary>,
    obstacles: Vec<Obstacle>,
    pruning: bool,
    planar_singletons: bool,
    neighbour_radius_m: Option<f64>,
    drive_limits: Option<DriveLimits>,
}

impl BarrierConfigBuilder {
    fn new(profile: Profile) -> Self {
        Self {
            profile,
            mode: Mode::Centralized,
            unicycle: false,
            projection_distance_m: None,
            safety_distance_m: None,
            gain: None,
            speed_limit_mps: None,
            boundary: None,
            obstacles: Vec::new(),
            pruning: true,
            planar_singletons: true,
            neighbour_radius_m: None,
            drive_limits: None,
        }
    }
    /// Centralized (default) or decentralized.
    pub fn mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }
    /// Single-integrator robots (default).
    pub fn single_integrator(mut self) -> Self {
        self.unicycle = false;
        self
    }
    /// Unicycle robots, certified through the projection point.
    pub fn unicycle(mut self) -> Self {
        self.unicycle = true;
        self
    }
    /// Projection distance `d` for unicycles.
    pub fn projection_distance_m(mut self, d: f64) -> Self {
        self.projection_distance_m = Some(d);
        self
    }
    /// `D_s` between robot centres.
    pub fn safety_distance_m(mut self, d: f64) -> Self {
        self.safety_distance_m = Some(d);
        self
    }
    /// Barrier gain `gamma`.
    pub fn gain(mut self, gamma: f64) -> Self {
        self.gain = Some(gamma);
        self
    }
    /// Speed bound `alpha`.
    pub fn speed_limit_mps(mut self, alpha: f64) -> Self {
        self.speed_limit_mps = Some(alpha);
        self
    }
    /// Arena walls (none by default).
    pub fn boundary(mut self, boundary: Boundary) -> Self {
        self.boundary = Some(boundary);
        self
    }
    /// Add one static obstacle.
    pub fn obstacle(mut self, obstacle: Obstacle) -> Self {
        self.obstacles.push(obstacle);
        self
    }
    /// Add static obstacles.
    pub fn obstacles(mut self, obstacles: impl IntoIterator<Item = Obstacle>) -> Self {
        self.obstacles.extend(obstacles);
        self
    }
    /// `true` (default): exact pruning, clusters, no solve when nothing is
    /// violated. `false`: the dense baseline, one QP with every row, always
    /// solved with clarabel (centralized only).
    pub fn pruning(mut self, on: bool) -> Self {
        self.pruning = on;
        self
    }
    /// `true` (default): clusters of one robot (2 variables) are solved by the
    /// exact planar projection (checked against clarabel in the tests);
    /// `false`: clarabel for every cluster.
    pub fn planar_singletons(mut self, on: bool) -> Self {
        self.planar_singletons = on;
        self
    }
    /// Decentralized neighbourhood radius; default `r*` (every row that can
    /// be active is seen). Smaller radii are allowed above the safety distance.
    pub fn neighbour_radius_m(mut self, r: f64) -> Self {
        self.neighbour_radius_m = Some(r);
        self
    }
    /// Enforce unicycle wheel limits (none by default).
    pub fn drive_limits(mut self, limits: DriveLimits) -> Self {
        self.drive_limits = Some(limits);
        self
    }

    /// Validate and freeze.
    ///
    /// # Errors
    /// A [`ConfigError`] naming the first invalid setting.
    pub fn build(self) -> Result<BarrierConfig, ConfigError> {
        let with_boundary = self.boundary.is_some();
        let (ds, gain, alpha, d_default) = match (self.profile, self.unicycle, with_boundary) {
            (Profile::Rps, true, true) => (0.12, 150.0, 0.2, 0.03),
            (Profile::Rps, true, false) => (0.15, 100.0, 0.2, 0.05),
            (Profile::Rps, false, _) => (0.15, 100.0, 0.2, 0.0),
            (Profile::Paper, _, _) => (0.08, 10.0, 0.1, 0.03),
        };
        let ds = positive("safety_distance_m", self.safety_distance_m.unwrap_or(ds))?;
        let gain = positive("gain", self.gain.unwrap_or(gain))?;
        let alpha = positive("speed_limit_mps", self.speed_limit_mps.unwrap_or(alpha))?;
        let dynamics = if self.unicycle {
            let d = self.projection_distance_m.unwrap_or(d_default);
            Dynamics::Unicycle {
                projection_distance_m: positive("projection_distance_m", d)?,
            }
        } else {
            if self.projection_distance_m.is_some() {
                return Err(ConfigError::UnicycleOnly {
                    field: "projection_distance_m",
                });
            }
            if self.drive_limits.is_some() {
                return Err(ConfigError::UnicycleOnly {
                    field: "drive_limits",
                });
            }
            Dynamics::SingleIntegrator
        };
        if let Some(l) = self.drive_limits {
            positive("drive_limits.base_length_m", l.base_length_m)?;
            positive(
                "drive_limits.wheel_speed_limit_mps",
                l.wheel_speed_limit_mps,
            )?;
        }
        let d = match dynamics {
            Dynamics::SingleIntegrator => 0.0,
            Dynamics::Unicycle {
                projection_distance_m,
            } => projection_distance_m,
        };
        let si_ds = ds + 2.0 * d;
        if let Some(b) = self.boundary {
            for (axis, min_m, max_m) in [("x", b.x_min_m, b.x_max_m), ("y", b.y_min_m, b.y_max_m)] {
                finite("boundary", min_m)?;
                finite("boundary", max_m)?;
                if max_m - min_m <= si_ds {
                    return Err(ConfigError::BoundaryTooSmall {
                        axis,
                        min_m,
                        max_m,
                        safety_distance_m: si_ds,
                    });
                }
            }
        }
        for (index, o) in self.obstacles.iter().enumerate() {
            let ok = match *o {
                Obstacle::Point { centre_m, radius_m } => {
                    if !(radius_m >= 0.0 && radius_m.is_finite()) {
                        return Err(ConfigError::InvalidObstacle {
                            index,
                            reason: "radius must be finite and >= 0",
                        });
                    }
                    centre_m.iter().all(|v| v.is_finite())
                }
                Obstacle::Segment { start_m, end_m } => {
                    start_m.iter().chain(&end_m).all(|v| v.is_finite())
                }
            };
            if !ok {
                return Err(ConfigError::InvalidObstacle {
                    index,
                    reason: "coordinates must be finite",
                });
            }
        }
        let speed_set = SpeedSet::new(self.profile, alpha);
        let prune_radius_m =
            rows::prune_radius_m(self.profile, gain, si_ds, speed_set.max_norm_mps());
        let neighbour_radius_m = match self.neighbour_radius_m {
            None => prune_radius_m,
            Some(r) => {
                finite("neighbour_radius_m", r)?;
                if r <= si_ds {
                    return Err(ConfigError::NeighbourRadiusTooSmall {
                        radius_m: r,
                        safety_distance_m: si_ds,
                    });
                }
                r
            }
        };
        Ok(BarrierConfig {
            profile: self.profile,
            mode: self.mode,
            dynamics,
            safety_distance_m: ds,
            gain,
            speed_limit_mps: alpha,
            boundary: self.boundary,
            obstacles: self.obstacles,
            pruning: self.pruning,
            planar_singletons: self.planar_singletons,
            neighbour_radius_m,
            drive_limits: self.drive_limits,
            si_safety_distance_m: si_ds,
            speed_set,
            prune_radius_m,
        })
    }
}

fn finite(field: &'static str, value: f64) -> Result<f64, ConfigError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ConfigError::NonFinite { field, value })
    }
}

fn positive(field: &'static str, value: f64) -> Result<f64, ConfigError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ConfigError::NotPositive { field, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rps_defaults_follow_v2() {
        let c = BarrierConfig::builder(Profile::Rps).build().unwrap();
        assert_eq!(
            (c.safety_distance_m(), c.gain(), c.speed_limit_mps()),
            (0.15, 100.0, 0.2)
        );
        let u = BarrierConfig::builder(Profile::Rps)
            .unicycle()
            .build()
            .unwrap();
        assert_eq!(
            u.dynamics(),
            Dynamics::Unicycle {
                projection_distance_m: 0.05
            }
        );
        assert!((u.si_safety_distance_m() - 0.25).abs() < 1e-15);
        let b = BarrierConfig::builder(Profile::Rps)
            .unicycle()
            .boundary(Boundary::from_array([-1.6, 1.6, -1.0, 1.0]))
            .build()
            .unwrap();
        assert_eq!((b.safety_distance_m(), b.gain()), (0.12, 150.0));
        assert!((b.si_safety_distance_m() - 0.18).abs() < 1e-15);
    }

    #[test]
    fn invalid_settings_are_errors() {
        let e = |b: BarrierConfigBuilder| b.build().unwrap_err();
        let p = || BarrierConfig::builder(Profile::Paper);
        assert!(matches!(
            e(p().gain(0.0)),
            ConfigError::NotPositive { field: "gain", .. }
        ));
        assert!(matches!(
            e(p().safety_distance_m(f64::NAN)),
            ConfigError::NonFinite { .. }
        ));
        assert!(matches!(
            e(p().speed_limit_mps(-1.0)),
            ConfigError::NotPositive { .. }
        ));
        assert!(matches!(
            e(p().projection_distance_m(0.1)),
            ConfigError::UnicycleOnly { .. }
        ));
        assert!(matches!(
            e(p().unicycle().projection_distance_m(0.0)),
            ConfigError::NotPositive { .. }
        ));
        assert!(matches!(
            e(p().boundary(Boundary::from_array([1.0, -1.0, -1.0, 1.0]))),
            ConfigError::BoundaryTooSmall { axis: "x", .. }
        ));
        assert!(matches!(
            e(p().neighbour_radius_m(0.05)),
            ConfigError::NeighbourRadiusTooSmall { .. }
        ));
        let bad = Obstacle::Point {
            centre_m: [0.0, f64::INFINITY],
            radius_m: 0.0,
        };
        assert!(matches!(
            e(p().obstacle(bad)),
            ConfigError::InvalidObstacle { index: 0, .. }
        ));
    }

    #[test]
    fn default_neighbour_radius_is_the_prune_radius() {
        let c = BarrierConfig::builder(Profile::Paper)
            .mode(Mode::Decentralized)
            .build()
            .unwrap();
        assert_eq!(c.neighbour_radius_m(), c.prune_radius_m());
        assert!(c.prune_radius_m() > c.si_safety_distance_m());
    }
}
