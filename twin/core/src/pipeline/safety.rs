//! The safety-filter stage: the barrier certificates of `twin-barrier`.
//!
//! With `[safety] enabled = true` (the default) every command passes through
//! a [`SafetyFilter`] configured from the scene: unicycle dynamics through
//! the projection point, the scene's boundary and obstacles, and the
//! robots' wheel limits as extra rows (so the per-wheel clipping of the
//! actuate stage never changes a certified command). Unset numbers take
//! the twin's defaults, stated in [`SafetyStage::new`]. With barriers off,
//! commands pass through, except that a non-finite command brakes its robot
//! to zero: the stage never outputs NaN.

use serde::{Deserialize, Serialize};
use twin_barrier::{
    BarrierConfig, Boundary, ConfigError, ConstraintKind, DriveLimits, Mode,
    Obstacle as BarrierObstacle, Profile, SafetyFilter, Wall,
};

use super::safety_status::{RowKind, SafetyStatus};
use crate::model::RobotModel;
use crate::scene::{BarrierMode, BarrierProfile, BarrierSolver, Obstacle, SafetySettings, Scene};

/// A barrier row that holds with equality at the safe command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ActiveRow {
    /// Which barrier the row certifies.
    pub kind: RowKind,
    /// The (lower-index) robot.
    pub robot: usize,
    /// The other robot (pairs), the wall (0 x_max, 1 x_min, 2 y_max,
    /// 3 y_min) or the obstacle index; `None` for speed and drive rows.
    pub other: Option<usize>,
}

impl ActiveRow {
    fn from_kind(kind: ConstraintKind) -> Self {
        let (robot, other) = match kind {
            ConstraintKind::Pair { i, j } => (i, Some(j)),
            ConstraintKind::Boundary { robot, wall } => (
                robot,
                Some(match wall {
                    Wall::XMax => 0,
                    Wall::XMin => 1,
                    Wall::YMax => 2,
                    Wall::YMin => 3,
                }),
            ),
            ConstraintKind::Obstacle { robot, obstacle } => (robot, Some(obstacle)),
            ConstraintKind::Speed { robot } | ConstraintKind::Drive { robot } => (robot, None),
        };
        Self {
            kind: RowKind::from(kind),
            robot,
            other,
        }
    }
}

/// The barrier settings a run uses, defaults applied (recorded in the
/// run's log, where the video and rerun read them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectiveSafety {
    pub safety_distance_m: f64,
    pub gain: f64,
    pub speed_limit_mps: f64,
    pub projection_distance_m: f64,
    pub wheel_limits: bool,
    /// What the user should know about these values (e.g. a safety
    /// distance below what the end-of-run checks accept).
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// Which barrier certificates filter a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyLayer {
    /// The scene's `[safety]` (the experiment's).
    #[default]
    Scene,
    /// The testbed's own ([`testbed_settings`]), as between experiments.
    Testbed,
}

/// The testbed's own barrier certificates, which drive its robots between
/// experiments: the rps V2 simulator's initialization phase drives robots
/// from their charger slots under `create_unicycle_barrier_certificate_with_boundary()`
/// with its defaults, not under the user's certificates. Here: the `rps`
/// profile's defaults (`D_s` 0.12 m, gain 150, projection 0.03 m, the
/// octagon at 0.2 m/s), centralized, the wheel limits certified, in the
/// scene's boundary (and, through the filter, its obstacles), on whether or
/// not the scene turns its own barriers off.
#[must_use]
pub fn testbed_settings(scene: &Scene) -> SafetySettings {
    SafetySettings {
        enabled: true,
        profile: BarrierProfile::Rps,
        mode: BarrierMode::Centralized,
        solver: scene.safety.solver,
        safety_distance_m: None,
        gain: None,
        speed_limit_mps: None,
        projection_distance_m: crate::scene::RPS_PROJECTION_DISTANCE_M,
        neighbour_radius_m: None,
        boundary: scene.safety.boundary,
        wheel_limits: true,
    }
}

/// Per-step outputs of the stage, written into the step record.
pub struct SafetyOut<'a> {
    pub safe: &'a mut Vec<[f64; 2]>,
    pub modified: &'a mut [bool],
    pub deviation_mps: &'a mut [f64],
    pub braked: &'a mut [bool],
    pub active: &'a mut Vec<ActiveRow>,
}

/// The safety filter of a run.
pub struct SafetyStage {
    filter: Option<SafetyFilter>,
    effective: Option<EffectiveSafety>,
}

impl SafetyStage {
    /// The filter `scene` asks for. Defaults of unset `[safety]` numbers:
    /// - `rps`: exactly those of the simulator function it stands for,
    ///   `create_uni_barrier_certificate_with_boundary` (the twin always
    ///   certifies the boundary): `D_s` 0.12 m, gain 150, projection 0.03 m
    ///   (the scene's default), octagon 0.2 m/s;
    /// - `paper`: `D_s` 0.08 m raised to at least the robot's diameter +
    ///   0.04 m, gain 10, the robot's top speed.
    ///
    /// A user's value is never changed; a safety distance below the end of
    /// run checks' too-close distance is reported in the settings' warnings.
    pub fn new(scene: &Scene, model: &RobotModel) -> Result<Self, ConfigError> {
        Self::with_settings(scene, &scene.safety, model)
    }

    /// The testbed's own safety layer, which filters the steps between
    /// experiments (the drive-in from the chargers and the return to them):
    /// [`testbed_settings`] in `scene`'s arena, whatever the scene's
    /// `[safety]` says. Its settings carry no warnings: the values are the
    /// testbed's, not the user's, and the end-of-run checks do not count the
    /// steps it filters.
    pub fn testbed(scene: &Scene, model: &RobotModel) -> Result<Self, ConfigError> {
        let mut stage = Self::with_settings(scene, &testbed_settings(scene), model)?;
        if let Some(e) = &mut stage.effective {
            e.warnings.clear();
        }
        Ok(stage)
    }

    /// The filter `settings` ask for in `scene`'s arena (its obstacles and
    /// time step), with the defaults of [`new`](Self::new).
    pub fn with_settings(
        scene: &Scene,
        settings: &SafetySettings,
        model: &RobotModel,
    ) -> Result<Self, ConfigError> {
        let s = settings;
        let projection_distance_m = s.projection_distance_m;
        if !s.enabled {
            return Ok(Self {
                filter: None,
                effective: None,
            });
        }
        let profile = match s.profile {
            BarrierProfile::Paper => Profile::Paper,
            BarrierProfile::Rps => Profile::Rps,
        };
        let mut b = BarrierConfig::builder(profile)
            .unicycle()
            .projection_distance_m(projection_distance_m)
            .mode(match s.mode {
                BarrierMode::Centralized => Mode::Centralized,
                BarrierMode::Decentralized => Mode::Decentralized,
            })
            .boundary(Boundary::from_array(s.boundary))
            .active_set(s.solver == BarrierSolver::ActiveSet);
        for o in &scene.obstacles {
            match o {
                Obstacle::Point { p, radius_m } => {
                    b = b.obstacle(BarrierObstacle::Point {
                        centre_m: *p,
                        radius_m: *radius_m,
                    });
                }
                _ => {
                    for [a, e] in o.edges() {
                        b = b.obstacle(BarrierObstacle::Segment {
                            start_m: a,
                            end_m: e,
                        });
                    }
                }
            }
        }
        // The profile's defaults, to raise them where the robot needs it.
        let defaults = b.clone().build()?;
        let safety_distance_m = s.safety_distance_m.unwrap_or(match profile {
            Profile::Paper => defaults.safety_distance_m().max(model.diameter_m + 0.04),
            Profile::Rps => defaults.safety_distance_m(),
        });
        let speed_limit_mps = s.speed_limit_mps.unwrap_or(match profile {
            Profile::Paper => model.max_speed_mps,
            Profile::Rps => defaults.speed_limit_mps(),
        });
        b = b
            .safety_distance_m(safety_distance_m)
            .speed_limit_mps(speed_limit_mps);
        if let Some(g) = s.gain {
            b = b.gain(g);
        }
        if let Some(r) = s.neighbour_radius_m {
            b = b.neighbour_radius_m(r);
        }
        if s.wheel_limits {
            b = b.drive_limits(DriveLimits {
                base_length_m: model.base_length_m,
                wheel_speed_limit_mps: model.wheel_radius_m * model.max_wheel_speed_radps,
            });
        }
        // The robot as the twin moves it: the model's gap on the rates, the
        // command held for one step (axle Euler step, exact rotation), so a
        // certified point velocity is the one achieved; and a barrier the
        // world pushed us past is recovered from (relaxed, counted), not
        // a deadlock of braked robots.
        b = b
            .unicycle_gap(model.gap)
            .step_s(scene.dt_s)
            .relax_infeasible(true)
            // The contact world is single precision: a step's rounding moves
            // a robot by up to ~2e-7 m (f32 ulp at 2 m), measured worst pair
            // deficit 9e-7 m over a 15 s run; 1e-5 m leaves 10x room.
            .state_resolution_m(1e-5);
        let config = b.build()?;
        let mut warnings = Vec::new();
        let too_close_m = model.diameter_m + crate::checks::COLLISION_OFFSET_M;
        if config.safety_distance_m() < too_close_m {
            warnings.push(format!(
                "the barriers keep robot centres {:.3} m apart ({}), less than the end-of-run checks' too-close distance {too_close_m:.3} m (the robot's {:.3} m diameter + 0.025 m): robots the barriers let through can still count as too close",
                config.safety_distance_m(),
                if s.safety_distance_m.is_some() { "the scene's safety_distance_m" } else { "the profile's default" },
                model.diameter_m
            ));
        }
        let effective = EffectiveSafety {
            safety_distance_m: config.safety_distance_m(),
            gain: config.gain(),
            speed_limit_mps: config.speed_limit_mps(),
            projection_distance_m,
            wheel_limits: s.wheel_limits,
            warnings,
        };
        Ok(Self {
            filter: Some(SafetyFilter::new(config)),
            effective: Some(effective),
        })
    }

    /// The settings in force (`None` with barriers off).
    #[must_use]
    pub fn effective(&self) -> Option<&EffectiveSafety> {
        self.effective.as_ref()
    }

    /// Filters `nominal` unicycle commands of robots at `poses`; returns the
    /// step's status.
    pub fn filter(
        &mut self,
        poses: &[[f64; 3]],
        nominal: &[[f64; 2]],
        out: SafetyOut<'_>,
    ) -> SafetyStatus {
        out.active.clear();
        let Some(filter) = &mut self.filter else {
            return pass_through(nominal, out);
        };
        let o = filter
            .filter(poses, nominal)
            .expect("one command per pose, by construction");
        out.safe.clear();
        out.safe.extend_from_slice(&o.commands);
        out.modified.copy_from_slice(&o.modified);
        out.deviation_mps.copy_from_slice(&o.deviation_mps);
        for (b, r) in out.braked.iter_mut().zip(&o.braked) {
            *b = r.is_some();
        }
        out.active
            .extend(o.active.iter().map(|a| ActiveRow::from_kind(a.kind)));
        o.status.into()
    }
}

/// Barriers off: commands unchanged, non-finite ones braked to zero.
fn pass_through(nominal: &[[f64; 2]], out: SafetyOut<'_>) -> SafetyStatus {
    out.safe.clear();
    let mut status = SafetyStatus::PassThrough;
    for (i, u) in nominal.iter().enumerate() {
        let finite = u.iter().all(|v| v.is_finite());
        out.safe.push(if finite { *u } else { [0.0, 0.0] });
        out.modified[i] = !finite;
        out.braked[i] = !finite;
        out.deviation_mps[i] = 0.0;
        if !finite {
            status = SafetyStatus::NonFiniteInput;
        }
    }
    status
}
