//! [`BarrierConfigBuilder`]: defaults per profile, validation, freezing.

use crate::config::{BarrierConfig, Boundary, DriveLimits, Dynamics, Mode, Obstacle, Profile};
use crate::rows::{self, SpeedSet};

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
    /// Octagon faces were given for a profile whose speed set is a box.
    #[error("`octagon_faces_mps` only applies to the rps profile")]
    OctagonNeedsRps,
    /// A projection distance or drive limits were given for single integrators.
    #[error("`{field}` only applies to unicycle dynamics")]
    UnicycleOnly {
        /// The setting.
        field: &'static str,
    },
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
    octagon_faces_mps: Option<[f64; 8]>,
    boundary: Option<Boundary>,
    obstacles: Vec<Obstacle>,
    pruning: bool,
    planar_singletons: bool,
    active_set: bool,
    interior_point: bool,
    neighbour_radius_m: Option<f64>,
    drive_limits: Option<DriveLimits>,
    gap: Option<[f64; 3]>,
    step_s: Option<f64>,
    relax_infeasible: bool,
    state_resolution_m: f64,
}

impl BarrierConfigBuilder {
    pub(crate) fn new(profile: Profile) -> Self {
        Self {
            profile,
            mode: Mode::Centralized,
            unicycle: false,
            projection_distance_m: None,
            safety_distance_m: None,
            gain: None,
            speed_limit_mps: None,
            octagon_faces_mps: None,
            boundary: None,
            obstacles: Vec::new(),
            pruning: true,
            planar_singletons: true,
            active_set: true,
            interior_point: true,
            neighbour_radius_m: None,
            drive_limits: None,
            gap: None,
            step_s: None,
            relax_infeasible: false,
            state_resolution_m: 0.0,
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
    /// The rps octagon with its faces one by one: face `k` (outward normal
    /// at `k pi/4`) is `n_k^T u <= faces_mps[k]`, each positive (the
    /// default is `alpha cos(pi/8)` for all eight). Only for
    /// [`Profile::Rps`]; replaces the speed set `speed_limit_mps` gives.
    pub fn octagon_faces_mps(mut self, faces_mps: [f64; 8]) -> Self {
        self.octagon_faces_mps = Some(faces_mps);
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
    /// Centralized: `true` (default) solves clusters of one robot (2
    /// variables) with the exact planar projection (checked against clarabel
    /// in the tests); `false` sends every cluster to clarabel. The
    /// decentralized per-robot QPs always use the planar projection, with
    /// clarabel as the fallback.
    pub fn planar_singletons(mut self, on: bool) -> Self {
        self.planar_singletons = on;
        self
    }
    /// Centralized with pruning: `true` (default) solves each violated
    /// cluster with the exact dual active-set method, warm-started from the
    /// previous call's active rows, and falls back to clarabel only where it
    /// gives up (counted in [`FilterStats`](crate::FilterStats)); `false`
    /// solves every cluster of more than one robot with clarabel over a lazy
    /// working set (the previous solver path, kept as the baseline).
    pub fn active_set(mut self, on: bool) -> Self {
        self.active_set = on;
        self
    }
    /// With [`Self::active_set`]: `true` (default) solves large clusters
    /// (the crowd's jams) by the sparse interior-point method first,
    /// finished exactly on the active set it identifies, the active-set
    /// method taking over where it does not converge; `false` leaves every
    /// cluster to the active-set method.
    pub fn interior_point(mut self, on: bool) -> Self {
        self.interior_point = on;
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

    /// Unicycles: the robot moves with `x' = a1 v cos th, y' = a2 v sin th,
    /// th' = a3 omega` (the sim-to-hardware gap). The filter maps commands
    /// to projection-point velocities and back through this model, so a
    /// certified point velocity is the one the robot achieves. Default
    /// `[1, 1, 1]` (the ideal unicycle, the profiles' map).
    pub fn unicycle_gap(mut self, gap: [f64; 3]) -> Self {
        self.gap = Some(gap);
        self
    }
    /// Unicycles: commands are held for `dt` seconds and the robot's axle
    /// moves by an Euler step while its heading turns exactly; the map is
    /// then the exact one-step displacement of the projection point (see
    /// `motion`), so the discrete-time safety argument holds. Default: the
    /// continuous-time map.
    pub fn step_s(mut self, dt: f64) -> Self {
        self.step_s = Some(dt);
        self
    }
    /// `true`: a QP made infeasible by barriers already violated (`h < 0`,
    /// pushed there by the world, not by the filter) is solved again with
    /// every violated row's separation demand `b < 0` relaxed to `b = 0`
    /// ("do not get closer"), which `u = 0` meets, so it is feasible; the
    /// call's status is `relaxed` and the stats count it. Rows of coincident
    /// robots (no direction to separate in) still brake. Default `false`:
    /// infeasible clusters brake (the profiles' behaviour).
    pub fn relax_infeasible(mut self, on: bool) -> Self {
        self.relax_infeasible = on;
        self
    }

    /// Positions are only known to within `r` metres (the caller's state
    /// resolution: say a single-precision physics world): a pair, wall or
    /// obstacle violated by at most `r` counts as exactly on its boundary
    /// (`h = 0`: "do not get closer") rather than as a violation that asks
    /// for separation. Default 0 (only `1e-12 m^2` of rounding is forgiven).
    pub fn state_resolution_m(mut self, r: f64) -> Self {
        self.state_resolution_m = r;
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
        let gap = self.gap.unwrap_or([1.0; 3]);
        if self.gap.is_some() || self.step_s.is_some() {
            if !self.unicycle {
                return Err(ConfigError::UnicycleOnly {
                    field: if self.gap.is_some() {
                        "unicycle_gap"
                    } else {
                        "step_s"
                    },
                });
            }
            for g in gap {
                positive("unicycle_gap", g)?;
            }
            if let Some(dt) = self.step_s {
                positive("step_s", dt)?;
            }
        }
        if !(self.state_resolution_m >= 0.0 && self.state_resolution_m.is_finite()) {
            return Err(ConfigError::NotPositive {
                field: "state_resolution_m",
                value: self.state_resolution_m,
            });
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
        let speed_set = match self.octagon_faces_mps {
            None => SpeedSet::new(self.profile, alpha),
            Some(_) if self.profile != Profile::Rps => {
                return Err(ConfigError::OctagonNeedsRps);
            }
            Some(faces) => {
                for f in faces {
                    positive("octagon_faces_mps", f)?;
                }
                SpeedSet::octagon(faces)
            }
        };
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
            active_set: self.active_set,
            interior_point: self.active_set && self.interior_point,
            neighbour_radius_m,
            drive_limits: self.drive_limits,
            gap,
            step_s: self.step_s,
            relax_infeasible: self.relax_infeasible,
            state_resolution_m: self.state_resolution_m,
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
