//! The twin: one run of a scene, step by step.

use std::time::Instant;

use rand_chacha::ChaCha8Rng;

use super::fleet::Fleet;
use super::mixed::Mixed;
use super::record::{Stage, StageTimes, StepRecord};
use super::safety::{SafetyLayer, SafetyOut, SafetyStage};
use super::safety_status::SafetyStatus;
use super::summary::{BatterySummary, RobotSummary, RunSummary, SafetySummary};
use crate::RobotId;
use crate::battery::Batteries;
use crate::checks::StepViolations;
use crate::checks::{CheckSettings, Checker, WallPush};
use crate::control::{CommandKind, Commands, Controller, ControllerRegistry, Observation};
use crate::model::RobotModel;
use crate::noise::{Stream, gaussian, stream};
use crate::proximity::Sweep;
use crate::scene::{Scene, SceneError};
use crate::score::DamageMeter;
use crate::sensors::Senses;
use crate::world::Body;
use crate::world::ContactWorld;
use twin_control::mapping::si_to_uni;

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum TwinError {
    /// The scene (or its controller's parameters) is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The scene's `[safety]` settings do not make a valid barrier filter.
    #[error("invalid [safety] settings: {0}")]
    Safety(#[from] twin_barrier::ConfigError),
    /// The controller returned the wrong number of commands.
    #[error("{0}")]
    Controller(String),
    /// The physical robots cannot be driven (a fleet refused them).
    #[error("physical robots: {0}")]
    Fleet(String),
}

/// One run of a scene: the contact world, the controller, the filter and
/// the scores, advanced one step at a time.
pub struct Twin {
    scene: Scene,
    /// The robot model of this run (the scene's, with this run's gap).
    model: RobotModel,
    seed: u64,
    world: ContactWorld,
    controller: Box<dyn Controller>,
    safety: SafetyStage,
    /// The testbed's own filter, for steps between experiments
    /// ([`SafetyLayer::Testbed`]).
    testbed_safety: SafetyStage,
    /// Whether a step used it.
    testbed_used: bool,
    damage: DamageMeter,
    checker: Checker,
    /// Robots pressing into boundary walls, for the boundary check.
    wall_push: WallPush,
    sweep: Sweep,
    observation_rng: ChaCha8Rng,
    dynamics_rng: ChaCha8Rng,
    ids: Vec<RobotId>,
    /// The physical robots, when a fleet is attached.
    mixed: Option<Mixed>,
    /// Whether each robot is followed through the fleet (scene order).
    physical: Vec<bool>,
    /// The virtual robots' batteries (`None` with `[battery] enabled = false`).
    batteries: Option<Batteries>,
    /// Neighbour sets and distance sensors (sense stage).
    senses: Senses,
    /// The first mistake of the controller (it returned the wrong number
    /// of commands): the run stops there.
    controller_error: Option<String>,
    record: StepRecord,
    step: u64,
    /// The step whose sense stage has run (and its time).
    sensed: Option<u64>,
    sense_time_s: f64,
    totals: Totals,
    started: Option<Instant>,
    wall_time_s: f64,
}

/// How [`Twin::step_with`] runs a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOptions {
    /// Count the step in the end-of-run checks (the testbed's simulator
    /// does not check the steps of its drive-in phase).
    pub checked: bool,
    /// Count an unchecked step as one of the simulator's iterations (the
    /// drive-in phase is; the twin's own braking after a script ends is not).
    pub counted: bool,
    /// Wall-clock time the commands took to make (s), reported as the
    /// control stage's.
    pub control_time_s: f64,
    /// The barrier certificates that filter the step: the scene's, or the
    /// testbed's own (its drive-in and return between experiments).
    pub safety: SafetyLayer,
}

impl Default for StepOptions {
    fn default() -> Self {
        Self {
            checked: true,
            counted: true,
            control_time_s: 0.0,
            safety: SafetyLayer::Scene,
        }
    }
}

/// What the controller sees, from the twin's fields.
fn observation<'a>(
    step: u64,
    record: &'a StepRecord,
    ids: &'a [RobotId],
    scene: &'a Scene,
    senses: &'a Senses,
) -> Observation<'a> {
    Observation {
        step,
        time_s: record.time_s,
        dt_s: scene.dt_s,
        ids,
        poses: &record.observed_poses,
        arena: &scene.arena,
        neighbours: senses.neighbours(),
        distances_m: senses.distances_m(),
    }
}

/// Per-robot tallies over the run.
#[derive(Debug, Clone, Default)]
struct Totals {
    stage_time_s: StageTimes,
    modified_steps: Vec<u64>,
    braked_steps: Vec<u64>,
    deviation_sum_mps: Vec<f64>,
    deviation_max_mps: Vec<f64>,
    min_pair_distance_m: Option<f64>,
    status_counts: std::collections::BTreeMap<SafetyStatus, u64>,
    battery_min_soc: Vec<f64>,
    cut_off_at_s: Vec<Option<f64>>,
    charging_s: Vec<f64>,
}

impl Twin {
    /// A run of `scene` with the controller its `[controller.<name>]` names,
    /// looked up in `registry`, and the random draws of `seed`.
    pub fn new(scene: &Scene, registry: &ControllerRegistry, seed: u64) -> Result<Self, TwinError> {
        let controller = registry.build_seeded(scene, seed)?;
        Self::with_controller(scene, controller, seed)
    }

    /// A run of `scene` driven by `controller`.
    pub fn with_controller(
        scene: &Scene,
        controller: Box<dyn Controller>,
        seed: u64,
    ) -> Result<Self, TwinError> {
        let n = scene.robots.len();
        let noise = &scene.noise;
        let mut model = scene.model.clone();
        let mut gap_rng = stream(seed, Stream::Gap);
        for (g, std) in model.gap.iter_mut().zip(noise.gap_std) {
            *g = (*g + gaussian(&mut gap_rng, std)).max(1e-3);
        }
        let mut initial_rng = stream(seed, Stream::Initial);
        let poses: Vec<[f64; 3]> = scene
            .robots
            .iter()
            .map(|r| {
                let p = r.pose;
                [
                    p[0] + gaussian(&mut initial_rng, noise.initial_position_std_m),
                    p[1] + gaussian(&mut initial_rng, noise.initial_position_std_m),
                    p[2] + gaussian(&mut initial_rng, noise.initial_heading_std_rad),
                ]
            })
            .collect();
        let world = ContactWorld::new(scene, &model, &poses);
        let senses = Senses::new(scene, &model, seed);
        let batteries = Batteries::new(scene, &model);
        let mut record = StepRecord {
            true_poses: poses.clone(),
            velocities: vec![[0.0; 3]; n],
            damage_j: vec![0.0; n],
            lost: vec![false; n],
            ..Default::default()
        };
        if let Some(b) = &batteries {
            record.battery = (0..n).map(|i| b.state(i)).collect();
        }
        Ok(Self {
            model,
            seed,
            world,
            controller,
            // The filter knows the nominal robot, not this run's gap.
            safety: SafetyStage::new(scene, &scene.model)?,
            testbed_safety: SafetyStage::testbed(scene, &scene.model)?,
            testbed_used: false,
            damage: DamageMeter::new(scene.model.mass_kg, &vec![0.0; n]),
            checker: Checker::new(CheckSettings::for_scene(scene)),
            wall_push: WallPush::default(),
            sweep: Sweep::default(),
            observation_rng: stream(seed, Stream::Observation),
            dynamics_rng: stream(seed, Stream::Dynamics),
            ids: scene.robots.iter().map(|r| r.id).collect(),
            mixed: None,
            physical: vec![false; n],
            senses,
            controller_error: None,
            record,
            step: 0,
            sensed: None,
            sense_time_s: 0.0,
            totals: Totals {
                modified_steps: vec![0; n],
                braked_steps: vec![0; n],
                deviation_sum_mps: vec![0.0; n],
                deviation_max_mps: vec![0.0; n],
                battery_min_soc: scene.robots.iter().map(|r| r.soc).collect(),
                cut_off_at_s: vec![None; n],
                charging_s: vec![0.0; n],
                ..Totals::default()
            },
            batteries,
            started: None,
            wall_time_s: 0.0,
            scene: scene.clone(),
        })
    }

    /// Attaches the physical robots of a mixed experiment: the scene's
    /// robots of kind `physical`, in scene order, are followed through
    /// `fleet` as kinematic bodies instead of being simulated. Without a
    /// fleet, physical robots are simulated like virtual ones.
    #[must_use]
    pub fn with_fleet(mut self, fleet: Box<dyn Fleet>) -> Self {
        let physical: Vec<usize> = self
            .scene
            .robots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.kind == crate::scene::RobotKind::Physical)
            .map(|(i, _)| i)
            .collect();
        for &i in &physical {
            self.physical[i] = true;
        }
        self.mixed = Some(Mixed::new(fleet, physical, &mut self.world));
        self
    }

    /// The virtual robots' batteries and the pads (`None` with batteries
    /// off): to read their state, or to advance robots that wait between
    /// experiments ([`Batteries::idle`]).
    #[must_use]
    pub fn batteries(&self) -> Option<&Batteries> {
        self.batteries.as_ref()
    }

    /// Gives robot `i` the battery `cell` (carried over from another run):
    /// its state of charge, charger state and what its firmware already
    /// reported. No-op with batteries off.
    pub fn set_battery_cell(&mut self, i: usize, cell: crate::battery::Cell) {
        if let Some(b) = &mut self.batteries {
            b.set_cell(i, cell);
            if let Some(r) = self.record.battery.get_mut(i) {
                *r = b.state(i);
            }
        }
    }

    /// The batteries, to change (fault a pad, advance waiting robots).
    pub fn batteries_mut(&mut self) -> Option<&mut Batteries> {
        self.batteries.as_mut()
    }

    /// Scene indices of the robots followed through a fleet (empty without
    /// one).
    #[must_use]
    pub fn physical_robots(&self) -> &[usize] {
        self.mixed.as_ref().map_or(&[], |m| m.physical())
    }

    /// Ends the run: an attached fleet stops every robot. [`run`](Self::run)
    /// calls it; call it yourself when stepping by hand.
    pub fn finish(&mut self) {
        if let Some(m) = &mut self.mixed {
            m.finish();
        }
    }

    /// Detaches the fleet (without stopping its robots), to drive the same
    /// physical robots in the next twin (the next maintenance cycle). From
    /// then on the physical robots are no longer followed.
    pub fn take_fleet(&mut self) -> Option<Box<dyn Fleet>> {
        let m = self.mixed.take()?;
        self.physical.iter_mut().for_each(|p| *p = false);
        Some(m.into_fleet())
    }

    /// The scene being run.
    #[must_use]
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The robot model of this run (with this run's gap coefficients).
    #[must_use]
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// Steps taken so far.
    #[must_use]
    pub fn steps_done(&self) -> u64 {
        self.step
    }

    /// Whether the scene's duration has been simulated, or the controller
    /// made a mistake ([`controller_error`](Self::controller_error)).
    #[must_use]
    pub fn is_finished(&self) -> bool {
        self.step >= self.scene.steps() || self.controller_error.is_some()
    }

    /// The controller's mistake that ended the run, if it made one (or the
    /// commands given to [`step_with`](Self::step_with) did not match the robots).
    #[must_use]
    pub fn controller_error(&self) -> Option<&str> {
        self.controller_error.as_deref()
    }

    /// The record of the step in the making: after [`observe`](Self::observe)
    /// its sense fields (true and observed poses, velocities), after a step
    /// all of it.
    #[must_use]
    pub fn record(&self) -> &StepRecord {
        &self.record
    }

    /// The end-of-run checks so far.
    #[must_use]
    pub fn check_counts(&self) -> crate::checks::CheckCounts {
        self.checker.counts()
    }

    /// Robot `i`'s true velocity `[vx_mps, vy_mps, omega_radps]` now.
    #[must_use]
    pub fn velocity(&self, i: usize) -> [f64; 3] {
        self.world.velocity(i)
    }

    /// The current true poses `[x_m, y_m, theta_rad]`, scene order.
    #[must_use]
    pub fn poses(&self) -> Vec<[f64; 3]> {
        (0..self.world.len()).map(|i| self.world.pose(i)).collect()
    }

    /// Advances one step through every stage and returns what it did.
    pub fn step(&mut self) -> &StepRecord {
        self.sense();
        let obs = observation(
            self.step,
            &self.record,
            &self.ids,
            &self.scene,
            &self.senses,
        );
        let clock = Instant::now();
        let mut commands = self.controller.command(&obs);
        let control_time_s = clock.elapsed().as_secs_f64();
        self.check_count(&mut commands, true);
        self.advance(
            commands,
            StepOptions {
                control_time_s,
                ..StepOptions::default()
            },
        )
    }

    /// What the controller of the coming step sees: runs its sense stage
    /// (once; [`step_with`](Self::step_with) then skips it). For code that
    /// drives the twin from outside (a script in another process).
    pub fn observe(&mut self) -> Observation<'_> {
        self.sense();
        observation(
            self.step,
            &self.record,
            &self.ids,
            &self.scene,
            &self.senses,
        )
    }

    /// Advances one step with `commands` instead of the controller's (one
    /// per robot, scene order; a non-finite command brakes its robot): the
    /// sense stage (unless [`observe`](Self::observe) ran it), then safety,
    /// actuate, physics and score. The wrong number of commands is a
    /// mistake as a controller's is ([`controller_error`](Self::controller_error)):
    /// every robot stops and the run is finished.
    pub fn step_with(&mut self, mut commands: Commands, options: StepOptions) -> &StepRecord {
        self.sense();
        self.check_count(&mut commands, false);
        self.advance(commands, options)
    }

    /// One command per robot, or the run's mistake: never padded or cut,
    /// the robots stop (zero commands) and the run ends with this step.
    /// `from_controller`: the scene's controller made them (else the caller
    /// of [`step_with`](Self::step_with)).
    fn check_count(&mut self, commands: &mut Commands, from_controller: bool) {
        let n = self.ids.len();
        if commands.values.len() == n {
            return;
        }
        let who = if from_controller {
            format!("the controller `{}` returned", self.scene.controller.name)
        } else {
            "step_with was given".to_string()
        };
        self.controller_error.get_or_insert_with(|| {
            format!(
                "{who} {} commands for {n} robots at step {}",
                commands.values.len(),
                self.step
            )
        });
        commands.values = vec![[0.0, 0.0]; n];
    }

    /// The sense stage of the coming step, once.
    fn sense(&mut self) {
        if self.sensed == Some(self.step) {
            return;
        }
        self.started.get_or_insert_with(Instant::now);
        let clock = Instant::now();
        let n = self.world.len();
        let dt = self.scene.dt_s;
        let r = &mut self.record;
        r.step = self.step;
        r.time_s = self.step as f64 * dt;

        // sense: the true state, and what the camera reports of it.
        r.true_poses.clear();
        r.velocities.clear();
        r.observed_poses.clear();
        let obs_std = self.scene.noise.observation_std;
        for i in 0..n {
            let p = self.world.pose(i);
            r.true_poses.push(p);
            r.velocities.push(self.world.velocity(i));
            let rng = &mut self.observation_rng;
            r.observed_poses.push([
                p[0] + gaussian(rng, obs_std[0]),
                p[1] + gaussian(rng, obs_std[1]),
                p[2] + gaussian(rng, obs_std[2]),
            ]);
        }
        if let Some(m) = &mut self.mixed {
            m.sense(
                self.step,
                r.time_s,
                &mut self.world,
                &mut r.true_poses,
                &mut r.observed_poses,
                &mut r.lost,
            );
            if !r.battery.is_empty() {
                m.power(&mut r.battery);
            }
        }
        self.senses.update(&r.true_poses, &r.observed_poses);
        self.sense_time_s = clock.elapsed().as_secs_f64();
        self.sensed = Some(self.step);
    }

    /// Every stage after control, with the step's `commands`.
    fn advance(&mut self, commands: Commands, options: StepOptions) -> &StepRecord {
        let started = *self.started.get_or_insert_with(Instant::now);
        let n = self.world.len();
        let r = &mut self.record;
        let control_clock = Instant::now();

        // control: the user's commands, as unicycle commands.
        r.nominal_kind = Some(commands.kind);
        debug_assert_eq!(commands.values.len(), n, "checked by check_count");
        r.raw_commands = commands.values;
        r.nominal.clear();
        let d = self.scene.safety.projection_distance_m;
        for (u, pose) in r.raw_commands.iter().zip(&r.observed_poses) {
            r.nominal.push(match commands.kind {
                CommandKind::Unicycle => *u,
                CommandKind::SingleIntegrator => si_to_uni(*u, *pose, d),
            });
        }
        // A lost physical robot, and a robot whose battery cut it off,
        // stand still: the filter sees them so.
        for (i, u) in r.nominal.iter_mut().enumerate() {
            let cut_off = r.battery.get(i).is_some_and(|b| b.cut_off);
            if r.lost[i] || cut_off {
                *u = [0.0, 0.0];
            }
        }
        let mut times = StageTimes {
            sense: self.sense_time_s,
            control: options.control_time_s + control_clock.elapsed().as_secs_f64(),
            ..StageTimes::default()
        };
        let mut clock = Instant::now();
        let mut lap = |stage: Stage, times: &mut StageTimes| {
            let now = Instant::now();
            *times.get_mut(stage) = (now - clock).as_secs_f64();
            clock = now;
        };

        // safety: the barrier certificates.
        r.modified.resize(n, false);
        r.deviation_mps.resize(n, 0.0);
        r.braked.resize(n, false);
        let stage = match options.safety {
            SafetyLayer::Scene => &mut self.safety,
            SafetyLayer::Testbed => {
                self.testbed_used = true;
                &mut self.testbed_safety
            }
        };
        let status = stage.filter(
            &r.observed_poses,
            &r.nominal,
            SafetyOut {
                safe: &mut r.safe,
                modified: &mut r.modified,
                deviation_mps: &mut r.deviation_mps,
                braked: &mut r.braked,
                active: &mut r.active_constraints,
            },
        );
        r.safety_status = status;
        lap(Stage::Safety, &mut times);

        // actuate: wheel limits, the gap and the motors.
        r.applied.clear();
        r.actuator_exceeded.clear();
        let mut targets = Vec::with_capacity(n);
        let vel_std = self.scene.noise.velocity_std_frac;
        for (i, u) in r.safe.iter().enumerate() {
            // v1 clamps speeds first and does not count what it clamped.
            let u = self.model.clamp_speed(*u);
            r.actuator_exceeded.push(self.model.exceeds_wheel_limits(u));
            // A robot without power does not move, whatever it is told.
            let powered = !r.battery.get(i).is_some_and(|b| b.cut_off);
            let a = if powered {
                self.model.clip_to_wheel_limits(u)
            } else {
                [0.0, 0.0]
            };
            r.applied.push(a);
            let rng = &mut self.dynamics_rng;
            let achieved = [
                a[0] * (1.0 + gaussian(rng, vel_std[0])),
                a[1] * (1.0 + gaussian(rng, vel_std[1])),
            ];
            targets.push(
                self.model
                    .rates(r.true_poses[i][2], achieved, self.model.gap),
            );
        }
        self.world.drive(&targets);
        if let Some(m) = &mut self.mixed {
            m.actuate(self.step, r.time_s, &r.safe, &r.lost);
        }
        // The motors' power: each virtual robot's cell over the step.
        r.power_events.clear();
        if let Some(b) = &mut self.batteries {
            let until_s = (self.step + 1) as f64 * self.scene.dt_s;
            b.step(
                until_s,
                &r.true_poses,
                &r.applied,
                &self.physical,
                &mut r.battery,
                &mut r.power_events,
            );
        }
        lap(Stage::Actuate, &mut times);

        // physics.
        self.world.step();
        lap(Stage::Physics, &mut times);

        // score: contacts, damage, checks.
        r.contacts.clear();
        r.contacts.extend_from_slice(self.world.contacts());
        r.in_contact.clear();
        r.in_contact
            .extend((0..n).map(|i| self.world.in_contact(i)));
        let speeds: Vec<f64> = (0..n)
            .map(|i| {
                let v = self.world.velocity(i);
                v[0].hypot(v[1])
            })
            .collect();
        self.damage.update(&speeds, &r.in_contact);
        r.damage_increment_j.clear();
        r.damage_increment_j
            .extend_from_slice(self.damage.increments_j());
        r.damage_j.clear();
        r.damage_j.extend_from_slice(self.damage.damage_j());
        r.poses_after.clear();
        r.poses_after.extend((0..n).map(|i| self.world.pose(i)));
        // The testbed's simulator validates the poses a step starts from,
        // where its robots (which meet no walls) would be.
        r.violations = if options.checked {
            let poses = self.wall_push.apply(&r.true_poses);
            self.checker.check_step(&poses, &r.actuator_exceeded)
        } else {
            if options.counted {
                self.checker.skip_step();
            }
            StepViolations::default()
        };
        let mut walls = vec![None; n];
        for c in &r.contacts {
            match (c.a, c.b) {
                (Body::Robot(i), Body::Wall) => walls[i] = Some(c.normal),
                (Body::Wall, Body::Robot(i)) => walls[i] = Some([-c.normal[0], -c.normal[1]]),
                _ => {}
            }
        }
        self.wall_push
            .update(&walls, &r.true_poses, &r.applied, self.scene.dt_s);
        let centres: Vec<[f64; 2]> = r.poses_after.iter().map(|p| [p[0], p[1]]).collect();
        r.min_pair_distance_m = self.sweep.closest_pair(&centres).map(|c| c.0);
        lap(Stage::Score, &mut times);

        r.stage_time_s = times;
        let t = &mut self.totals;
        t.stage_time_s.add(&times);
        for i in 0..n {
            t.modified_steps[i] += u64::from(r.modified[i]);
            t.braked_steps[i] += u64::from(r.braked[i]);
            t.deviation_sum_mps[i] += r.deviation_mps[i];
            t.deviation_max_mps[i] = t.deviation_max_mps[i].max(r.deviation_mps[i]);
        }
        if let Some(m) = r.min_pair_distance_m {
            t.min_pair_distance_m = Some(t.min_pair_distance_m.map_or(m, |b: f64| b.min(m)));
        }
        *t.status_counts.entry(r.safety_status).or_default() += 1;
        for (i, b) in r.battery.iter().enumerate() {
            t.battery_min_soc[i] = t.battery_min_soc[i].min(b.soc);
            if b.charger == crate::battery::ChargerState::Charging {
                t.charging_s[i] += self.scene.dt_s;
            }
        }
        for e in &r.power_events {
            if e.kind == crate::battery::PowerEventKind::CutOff && t.cut_off_at_s[e.robot].is_none()
            {
                t.cut_off_at_s[e.robot] = Some((self.step + 1) as f64 * self.scene.dt_s);
            }
        }
        self.step += 1;
        self.wall_time_s = started.elapsed().as_secs_f64();
        &self.record
    }

    /// Runs to the end of the scene's duration, handing every step to
    /// `on_step`, and returns the summary.
    pub fn run(&mut self, mut on_step: impl FnMut(&StepRecord)) -> RunSummary {
        while !self.is_finished() {
            let record = self.step();
            on_step(record);
        }
        self.finish();
        self.summary()
    }

    /// The summary of the run so far.
    #[must_use]
    pub fn summary(&self) -> RunSummary {
        let scene = &self.scene;
        let scores = self.damage.scores(&scene.damage);
        let steps = self.step;
        let t = &self.totals;
        let poses = self.poses();
        let robots = scene
            .robots
            .iter()
            .enumerate()
            .map(|(i, spec)| RobotSummary {
                id: spec.id,
                kind: spec.kind,
                damage_j: self.damage.damage_j()[i],
                safety_score: scores.robot_scores[i],
                modified_steps: t.modified_steps[i],
                braked_steps: t.braked_steps[i],
                lost_steps: self
                    .mixed
                    .as_ref()
                    .and_then(|m| {
                        m.physical()
                            .iter()
                            .position(|&p| p == i)
                            .map(|k| m.lost_steps[k])
                    })
                    .unwrap_or(0),
                mean_deviation_mps: if steps > 0 {
                    t.deviation_sum_mps[i] / steps as f64
                } else {
                    0.0
                },
                max_deviation_mps: t.deviation_max_mps[i],
                final_pose: poses[i],
                battery: self.record.battery.get(i).map(|b| BatterySummary {
                    initial_soc: spec.soc,
                    final_soc: b.soc,
                    min_soc: t.battery_min_soc[i].min(b.soc),
                    final_voltage_v: b.voltage_v,
                    charger: b.charger,
                    charging_s: t.charging_s[i],
                    cut_off_at_s: t.cut_off_at_s[i],
                    reported: b.reported,
                }),
            })
            .collect();
        let checks = self.checker.counts();
        let sim_time_s = steps as f64 * scene.dt_s;
        RunSummary {
            scene: scene.name.clone(),
            scene_file: scene.file.display().to_string(),
            scene_hash: scene.content_hash(),
            seed: self.seed,
            steps,
            sim_time_s,
            wall_time_s: self.wall_time_s,
            real_time_factor: if self.wall_time_s > 0.0 {
                sim_time_s / self.wall_time_s
            } else {
                f64::INFINITY
            },
            damage_j: scores.damage_j,
            safety_score: scores.safety_score,
            may_run_without_barriers: scores.may_run_without_barriers,
            robots,
            min_pair_distance_m: t.min_pair_distance_m,
            verdict: checks.verdict(scene.api_generation(), scene.dt_s),
            checks,
            safety: SafetySummary {
                enabled: scene.safety.enabled,
                profile: scene.safety.profile,
                mode: scene.safety.mode,
                settings: self.safety.effective().cloned(),
                testbed: if self.testbed_used {
                    self.testbed_safety.effective().cloned()
                } else {
                    None
                },
                status_steps: t.status_counts.clone(),
            },
            stage_time_s: t.stage_time_s,
            controller_error: self.controller_error.clone(),
        }
    }
}
