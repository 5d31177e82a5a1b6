//! Reading and checking a scene file.

use std::path::{Path, PathBuf};

use toml::Spanned;

use super::error::SceneError;
use super::raw::{RawObstacle, RawScene};
use super::types::{
    Arena, BatterySettings, Charger, ControllerSpec, DEFAULT_CHARGER_TOLERANCE_M, DamageThresholds,
    NoiseModel, Obstacle, RobotSpec, SafetySettings, Scene, dist,
};
use super::values::{Finite, point};
use crate::RobotId;
use crate::model::RobotModel;

use crate::id::REFERENCE_MARKERS;

/// The default arena of the current testbed (m).
pub const DEFAULT_BOUNDARY: [f64; 4] = [-1.6, 1.6, -1.0, 1.0];

/// Default time step: the tracker's 30 Hz.
pub const DEFAULT_DT_S: f64 = 1.0 / 30.0;

/// Default projection distance (m) of the paper profile.
pub const DEFAULT_PROJECTION_DISTANCE_M: f64 = 0.05;

/// Default projection distance (m) of the rps profile: the simulator's
/// `create_uni_barrier_certificate_with_boundary`.
pub const RPS_PROJECTION_DISTANCE_M: f64 = 0.03;

impl Scene {
    /// Reads and checks the scene at `path`.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        let source = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path.to_path_buf(),
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot read the scene file: {e}"),
            source_line: String::new(),
        })?;
        Scene::parse(&source, path)
    }

    /// Checks a scene given as text; `file` names it in errors.
    pub fn parse(source: &str, file: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let file = file.as_ref();
        let raw: RawScene =
            toml::from_str(source).map_err(|e| SceneError::from_toml(file, source, &e))?;
        Resolver {
            file,
            src: source,
            environment: false,
        }
        .resolve(raw)
    }

    /// Checks a scene that gives only the world a script runs in (arena,
    /// obstacles, chargers, model, safety, noise, damage, sensors): its
    /// `duration_s`, `[[robots]]` and `[controller]` may be left out, and
    /// are ignored if given. The result has no robots and an empty
    /// controller name, with every error located in `source` as
    /// [`parse`](Self::parse) locates them.
    pub fn parse_environment(source: &str, file: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let file = file.as_ref();
        let mut raw: RawScene =
            toml::from_str(source).map_err(|e| SceneError::from_toml(file, source, &e))?;
        raw.robots = None;
        raw.controller = None;
        raw.network = None;
        Resolver {
            file,
            src: source,
            environment: true,
        }
        .resolve(raw)
    }
}

/// The heading of a robot on a charger at `p`: facing into the arena, along
/// the inward normal of the nearest boundary wall (the bottom or top wall
/// when it is about as near as a side wall, as for the testbed's corner
/// slots, which face up or down).
fn facing_inwards(arena: &Arena, p: [f64; 2]) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let b = arena.boundary;
    let (bottom, top) = (p[1] - b[2], b[3] - p[1]);
    let (left, right) = (p[0] - b[0], b[1] - p[0]);
    if bottom.min(top) <= left.min(right) + 1e-3 {
        if bottom <= top { FRAC_PI_2 } else { -FRAC_PI_2 }
    } else if left <= right {
        0.0
    } else {
        PI
    }
}

struct Resolver<'a> {
    file: &'a Path,
    src: &'a str,
    /// Robots, controller and duration are optional (a script's world).
    environment: bool,
}

impl Resolver<'_> {
    fn err<T>(
        &self,
        span: std::ops::Range<usize>,
        message: impl Into<String>,
    ) -> Result<T, SceneError> {
        Err(SceneError::at(self.file, self.src, span, None, message))
    }

    /// A required field that is not there (located at the file's start).
    fn missing(&self, field: &str, message: &str) -> SceneError {
        SceneError::at(self.file, self.src, 0..0, Some(field.to_string()), message)
    }

    fn boundary(&self, b: &Spanned<[Finite; 4]>) -> Result<[f64; 4], SceneError> {
        let v = b.get_ref().map(f64::from);
        if v[0] >= v[1] || v[2] >= v[3] {
            return self.err(
                b.span(),
                "expected [x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max",
            );
        }
        Ok(v)
    }

    fn resolve(&self, raw: RawScene) -> Result<Scene, SceneError> {
        let dt_s = raw.dt_s.map_or(DEFAULT_DT_S, f64::from);
        let duration_s = match raw.duration_s {
            Some(d) => d.0,
            None if self.environment => f64::MAX,
            None => {
                return Err(self.missing(
                    "duration_s",
                    "missing field `duration_s` (simulated seconds)",
                ));
            }
        };
        if dt_s > duration_s {
            let at = self.src.find("dt_s").unwrap_or(0);
            return self.err(
                at..at + 4,
                format!("the time step {dt_s} s is longer than the duration {duration_s} s"),
            );
        }

        let boundary = match &raw.arena.boundary {
            Some(b) => self.boundary(b)?,
            None => DEFAULT_BOUNDARY,
        };
        let arena = Arena {
            boundary,
            walls: raw.arena.walls.unwrap_or(true),
        };

        let obstacles = raw
            .obstacles
            .iter()
            .map(|o| self.obstacle(o))
            .collect::<Result<Vec<_>, _>>()?;

        let mut model = RobotModel::profile(raw.model.profile.unwrap_or_default());
        let m = &raw.model;
        macro_rules! set {
            ($($field:ident),*) => { $( if let Some(v) = m.$field { model.$field = v.into(); } )* };
        }
        set!(
            mass_kg,
            diameter_m,
            wheel_radius_m,
            base_length_m,
            max_wheel_speed_radps,
            max_speed_mps,
            max_angular_speed_radps,
            max_accel_mps2,
            max_angular_accel_radps2,
            restitution,
            friction
        );
        if let Some(g) = m.gap {
            model.gap = g.map(f64::from);
        }

        let battery = BatterySettings {
            enabled: raw.battery.enabled.unwrap_or(true),
            initial_soc: raw.battery.initial_soc.map_or(1.0, f64::from),
        };
        let robots = self.robots(&raw, &arena, &obstacles, &model, &battery)?;
        let chargers = raw
            .chargers
            .iter()
            .map(|c| {
                let position = point(c.position);
                Charger {
                    position,
                    heading_rad: c
                        .heading_rad
                        .map_or_else(|| facing_inwards(&arena, position), f64::from),
                    tolerance_m: c.tolerance_m.map_or(DEFAULT_CHARGER_TOLERANCE_M, f64::from),
                    faulty: c.faulty.unwrap_or(false),
                }
            })
            .collect();

        let controller = match &raw.controller {
            Some(c) => {
                let mut names = c.get_ref().keys();
                let (Some(name), None) = (names.next(), names.next()) else {
                    return self.err(
                        c.span(),
                        "expected exactly one controller, written as a table `[controller.<name>]` with its parameters",
                    );
                };
                ControllerSpec {
                    name: name.clone(),
                    span: c.span(),
                }
            }
            None if self.environment => ControllerSpec {
                name: String::new(),
                span: 0..0,
            },
            None => {
                return Err(self.missing(
                    "controller",
                    "missing field `controller`: add a table `[controller.<name>]` with its parameters",
                ));
            }
        };

        let s = &raw.safety;
        let profile = s.profile.unwrap_or_default();
        let safety = SafetySettings {
            enabled: s.enabled.unwrap_or(true),
            profile,
            mode: s.mode.unwrap_or_default(),
            solver: s.solver.unwrap_or_default(),
            safety_distance_m: s.safety_distance_m.map(f64::from),
            gain: s.gain.map(f64::from),
            speed_limit_mps: s.speed_limit_mps.map(f64::from),
            projection_distance_m: s.projection_distance_m.map_or(
                match profile {
                    super::raw::BarrierProfile::Paper => DEFAULT_PROJECTION_DISTANCE_M,
                    super::raw::BarrierProfile::Rps => RPS_PROJECTION_DISTANCE_M,
                },
                f64::from,
            ),
            neighbour_radius_m: s.neighbour_radius_m.map(f64::from),
            boundary: match &s.boundary {
                Some(b) => self.boundary(b)?,
                None => boundary,
            },
            wheel_limits: s.wheel_limits.unwrap_or(true),
        };

        let n = &raw.noise;
        let noise = if n.enabled == Some(false) {
            NoiseModel::NONE
        } else {
            let d = NoiseModel::DEFAULT;
            NoiseModel {
                observation_std: n
                    .observation_std
                    .map_or(d.observation_std, |v| v.map(f64::from)),
                velocity_std_frac: n
                    .velocity_std_frac
                    .map_or(d.velocity_std_frac, |v| v.map(f64::from)),
                gap_std: n.gap_std.map_or(d.gap_std, |v| v.map(f64::from)),
                initial_position_std_m: n
                    .initial_position_std_m
                    .map_or(d.initial_position_std_m, f64::from),
                initial_heading_std_rad: n
                    .initial_heading_std_rad
                    .map_or(d.initial_heading_std_rad, f64::from),
            }
        };

        // Default thresholds: a robot may absorb the kinetic energy of a stop
        // from its model's top speed (the paper's footnote uses its robot's
        // 0.1 m/s; a GRITSBot X reaches 0.2 m/s: 1.2 mJ for 60 g), the whole
        // experiment twice that.
        let stop_j = model.kinetic_energy_j(model.max_speed_mps);
        let robot_default = raw.damage.robot_d_max_j.map_or(stop_j, f64::from);
        let damage = DamageThresholds {
            d_max_j: raw.damage.d_max_j.map_or(2.0 * stop_j, f64::from),
            robot_d_max_j: raw
                .robots
                .as_ref()
                .map_or(&[][..], |r| r.get_ref().as_slice())
                .iter()
                .map(|r| r.d_max_j.map_or(robot_default, f64::from))
                .collect(),
        };

        let seed = raw.seed.unwrap_or(0);
        let network =
            super::senses::network(self.file, self.src, raw.network.as_ref(), &robots, seed)?;
        let sensors = super::senses::sensors(raw.sensors.as_ref(), n.enabled != Some(false));

        let name = raw.name.unwrap_or_else(|| {
            self.file
                .file_stem()
                .map_or_else(|| "scene".to_string(), |s| s.to_string_lossy().into_owned())
        });
        Ok(Scene {
            file: PathBuf::from(self.file),
            source: self.src.to_string(),
            name,
            description: raw.description.unwrap_or_default(),
            duration_s,
            dt_s,
            seed,
            arena,
            obstacles,
            chargers,
            battery,
            model,
            robots,
            controller,
            safety,
            noise,
            damage,
            network,
            sensors,
        })
    }

    fn obstacle(&self, o: &Spanned<RawObstacle>) -> Result<Obstacle, SceneError> {
        let r = o.get_ref();
        let given = [r.segment.is_some(), r.polygon.is_some(), r.point.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return self.err(
                o.span(),
                "an obstacle needs exactly one of `segment`, `polygon` or `point`",
            );
        }
        if r.radius_m.is_some() && r.point.is_none() {
            return self.err(o.span(), "`radius_m` applies only to a `point` obstacle");
        }
        Ok(if let Some(s) = r.segment {
            Obstacle::Segment {
                a: point(s[0]),
                b: point(s[1]),
            }
        } else if let Some(p) = &r.polygon {
            if p.len() < 3 {
                return self.err(o.span(), "a polygon needs at least 3 points");
            }
            Obstacle::Polygon {
                points: p.iter().map(|q| point(*q)).collect(),
            }
        } else {
            Obstacle::Point {
                p: point(r.point.expect("checked above")),
                radius_m: r.radius_m.map_or(0.01, f64::from),
            }
        })
    }

    fn robots(
        &self,
        raw: &RawScene,
        arena: &Arena,
        obstacles: &[Obstacle],
        model: &RobotModel,
        battery: &BatterySettings,
    ) -> Result<Vec<RobotSpec>, SceneError> {
        let Some(robots) = &raw.robots else {
            if self.environment {
                return Ok(Vec::new());
            }
            return Err(self.missing(
                "robots",
                "missing field `robots`: add at least one `[[robots]]` table",
            ));
        };
        let list = robots.get_ref();
        if list.is_empty() {
            return self.err(robots.span(), "a scene needs at least one robot");
        }
        let mut out: Vec<RobotSpec> = Vec::with_capacity(list.len());
        for r in list {
            let id = RobotId(*r.id.get_ref());
            if out.iter().any(|o| o.id == id) {
                return self.err(r.id.span(), format!("robot id {id} is used twice"));
            }
            let default_marker = id.default_marker();
            let marker = r.marker.as_ref().map_or(default_marker, |m| *m.get_ref());
            let marker_span = r.marker.as_ref().map_or(r.id.span(), Spanned::span);
            if REFERENCE_MARKERS.contains(&marker) {
                return self.err(
                    marker_span,
                    format!(
                        "marker {marker} is reserved for the arena's reference markers (47-50)"
                    ),
                );
            }
            if out.iter().any(|o| o.marker == marker) {
                return self.err(
                    marker_span,
                    format!("marker {marker} is used by two robots"),
                );
            }
            let pose = r.pose.get_ref().map(f64::from);
            let p = [pose[0], pose[1]];
            if !arena.contains(p) {
                return self.err(
                    r.pose.span(),
                    format!(
                        "robot {id} starts at ({}, {}), outside the arena boundary {:?}",
                        p[0], p[1], arena.boundary
                    ),
                );
            }
            if let Some(o) = out
                .iter()
                .find(|o| dist([o.pose[0], o.pose[1]], p) < model.diameter_m)
            {
                return self.err(r.pose.span(), format!(
                    "robot {id} overlaps robot {} at the start (centres {:.3} m apart, diameter {} m)",
                    o.id, dist([o.pose[0], o.pose[1]], p), model.diameter_m));
            }
            if let Some(k) = obstacles
                .iter()
                .position(|o| o.distance_m(p) < model.radius_m())
            {
                return self.err(
                    r.pose.span(),
                    format!("robot {id} overlaps obstacle {k} at the start"),
                );
            }
            out.push(RobotSpec {
                id,
                kind: r.kind,
                pose,
                marker,
                soc: r.soc.map_or(battery.initial_soc, f64::from),
            });
        }
        Ok(out)
    }
}
