//! One maintenance cycle, as the testbed runs one experiment: the chosen
//! robots leave their chargers and drive to the experiment's initial
//! conditions ([`DriveIn`]), the experiment runs, then they return to free
//! chargers and dock ([`Docking`]), all in one twin (one contact world, the
//! experiment's barrier certificates throughout), with the robots resting
//! on other pads as static obstacles.
//!
//! After docking, each robot's charger decides: "charging" or "charged"
//! and the robot is done; "charging failed" and the pad is taken out of
//! service and the robot docks on another free pad; no power at all (off
//! the pad by more than its tolerance) and it docks again on the same pad;
//! at most `1 + dock_retries` rounds. Robots that stop answering (frozen)
//! or whose battery goes flat drop out and wait for an operator.

use serde::Serialize;
use twin_core::RobotId;
use twin_core::battery::Cell;
use twin_core::control::{Commands, Controller, Observation};
use twin_core::pipeline::{
    Fleet as PhysicalFleet, SafetyLayer, StepOptions, StepRecord, Twin, TwinError,
};
use twin_core::scene::{RobotKind, Scene};

use crate::dock::{DockSettings, DockStage, Docking};
use crate::drive::{DriveIn, DriveSettings};
use crate::fleet::{Fleet, OutReason, Service, cycle_scene};
use crate::phase::{Hold, PhaseController, PhaseStep};
use crate::watch::{Noticed, Watch};

/// How a cycle runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSettings {
    /// The drive-in.
    pub drive: DriveSettings,
    /// The docking.
    pub dock: DockSettings,
    /// Longest drive-in (s).
    pub drive_in_limit_s: f64,
    /// Longest docking round (s).
    pub dock_limit_s: f64,
    /// Docking rounds after the first.
    pub dock_retries: u32,
    /// A robot not heard for this long is frozen (s).
    pub heartbeat_timeout_s: f64,
    /// How long a docked robot stands still before its charger is read (s).
    pub settle_s: f64,
    /// The docking-miss fault: the robot's idea of its pad is off sideways
    /// by this much (m).
    pub miss_offset_m: f64,
    /// Battery samples every this much simulated time (s).
    pub trace_every_s: f64,
    /// Start the experiment as soon as every robot reached its initial
    /// conditions (one run); otherwise at the drive-in's time limit, the
    /// same time every cycle (continuous operation: injected freezes land
    /// in the experiment).
    pub start_on_arrival: bool,
}

impl Default for CycleSettings {
    fn default() -> Self {
        Self {
            drive: DriveSettings::V2,
            dock: DockSettings::default(),
            drive_in_limit_s: 60.0,
            dock_limit_s: 90.0,
            dock_retries: 2,
            heartbeat_timeout_s: 3.0,
            settle_s: 1.0,
            miss_offset_m: 0.06,
            trace_every_s: 30.0,
            start_on_arrival: false,
        }
    }
}

/// Faults injected into a cycle; index `j` is the experiment's robot `j`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CycleFaults {
    /// Robot `j`'s software freezes this long after the experiment starts (s).
    pub freeze_after_s: Vec<Option<f64>>,
    /// Robot `j` misses its pad on its first docking.
    pub miss: Vec<bool>,
    /// The pad robot `j` first docks on fails as it arrives.
    pub pad_fails: Vec<bool>,
}

/// How a robot's cycle ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "outcome")]
pub enum RobotOutcome {
    /// Docked on `pad` and charging.
    Docked { pad: usize },
    /// Out of rotation.
    Out { reason: OutReason },
}

/// One robot's cycle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleRobot {
    /// Fleet index.
    pub robot: usize,
    pub outcome: RobotOutcome,
    /// Docking rounds it needed (0: it never docked).
    pub dock_rounds: u32,
}

/// Something that happened in a cycle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleEvent {
    /// Twin time (s from the cycle's start).
    pub at_s: f64,
    /// Fleet index of the robot.
    pub robot: usize,
    /// What.
    pub what: String,
}

/// What a cycle did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleOutcome {
    pub robots: Vec<CycleRobot>,
    /// Steps of each phase: drive-in, experiment, return.
    pub drive_in_steps: u64,
    pub experiment_steps: u64,
    pub return_steps: u64,
    /// Whether every robot reached its initial conditions.
    pub drive_in_done: bool,
    /// Simulated time the cycle's robots drove (s).
    pub duration_s: f64,
    /// Damage over the cycle (J).
    pub damage_j: f64,
    /// Closest pair of robot centres over the cycle (m).
    pub min_pair_distance_m: Option<f64>,
    /// Steps of the experiment with robots too close (the end-of-run checks).
    pub too_close_steps: u64,
    pub events: Vec<CycleEvent>,
    /// Battery samples: twin time (s) and each robot's state of charge.
    pub samples: Vec<(f64, Vec<f64>)>,
}

/// Commands nothing; the cycle drives its twin with `step_with`.
struct Still;

impl Controller for Still {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        Commands::unicycle(vec![[0.0, 0.0]; obs.poses.len()])
    }
}

/// One cycle's twin and what watches it.
struct Run {
    twin: Twin,
    watch: Watch,
    chosen: Vec<usize>,
    noticed: Vec<Noticed>,
    events: Vec<CycleEvent>,
    samples: Vec<(f64, Vec<f64>)>,
    next_sample_s: f64,
    trace_every_s: f64,
    commands: Vec<[f64; 2]>,
}

impl Run {
    fn dt_s(&self) -> f64 {
        self.twin.scene().dt_s
    }

    fn now_s(&self) -> f64 {
        self.twin.steps_done() as f64 * self.dt_s()
    }

    fn event(&mut self, j: usize, what: impl Into<String>) {
        let at_s = self.now_s();
        self.events.push(CycleEvent {
            at_s,
            robot: self.chosen[j],
            what: what.into(),
        });
    }

    /// One step with `commands` (stalled robots held), handed to `sink`;
    /// reports drop-outs to `controller`.
    fn step(
        &mut self,
        mut commands: Commands,
        checked: bool,
        controller: Option<&mut dyn PhaseController>,
        sink: &mut dyn FnMut(&StepRecord),
    ) {
        let t = self.now_s();
        self.watch.hold_stalled(t, &mut commands.values);
        let dt = self.dt_s();
        let record = self.twin.step_with(
            commands,
            StepOptions {
                checked,
                counted: true,
                control_time_s: 0.0,
                // Between experiments the testbed's own certificates drive
                // the robots, as its simulator's drive-in does.
                safety: if checked {
                    SafetyLayer::Scene
                } else {
                    SafetyLayer::Testbed
                },
            },
        );
        sink(record);
        for e in &record.power_events {
            if e.robot < self.chosen.len() {
                self.events.push(CycleEvent {
                    at_s: record.time_s + dt,
                    robot: self.chosen[e.robot],
                    what: format!("status \"{}\"", e.kind.text()),
                });
            }
        }
        let end = record.time_s + dt;
        if end + 1e-9 >= self.next_sample_s {
            let soc = record.battery.iter().map(|b| b.soc).collect();
            self.samples.push((end, soc));
            self.next_sample_s += self.trace_every_s;
        }
        let mut noticed = std::mem::take(&mut self.noticed);
        self.watch.observe(record, dt, &mut noticed);
        let mut controller = controller;
        for n in &noticed {
            let (j, what) = match *n {
                Noticed::Frozen(j) => (j, "stopped answering: no heartbeat, frozen"),
                Noticed::CutOff(j) => (j, "battery flat: cut off"),
            };
            self.event(j, what);
            if let Some(c) = controller.as_deref_mut() {
                c.release(j);
            }
        }
        self.noticed = noticed;
    }

    /// Runs a phase controller for at most `limit_s`; returns (steps, done).
    fn phase(
        &mut self,
        controller: &mut dyn PhaseController,
        limit_s: f64,
        sink: &mut dyn FnMut(&StepRecord),
    ) -> (u64, bool) {
        let max = (limit_s / self.dt_s()).ceil() as u64;
        let mut commands = std::mem::take(&mut self.commands);
        let mut done = false;
        let mut steps = 0;
        // The maintenance controllers are designed for the ideal unicycle;
        // the robots move with the gap (they turn at 0.46 of the command):
        // their commands are scaled by its inverse, so a robot turns as fast
        // as its controller means it to (without, an approach whose turn
        // is too weak for its speed orbits its goal).
        let g = self.twin.model().gap;
        let (v_gain, w_gain) = (2.0 / (g[0] + g[1]), 1.0 / g[2]);
        while steps < max {
            let obs = self.twin.observe();
            if controller.command(&obs, &mut commands) == PhaseStep::Done {
                done = true;
                break;
            }
            let scaled = commands
                .iter()
                .map(|u| [u[0] * v_gain, u[1] * w_gain])
                .collect();
            self.step(
                Commands::unicycle(scaled),
                false,
                Some(&mut *controller),
                sink,
            );
            steps += 1;
        }
        self.commands = commands;
        (steps, done)
    }
}

/// Runs one cycle of `experiment` with the fleet's robots `chosen` (robot
/// `chosen[j]` takes the experiment's robot slot `j`) and its `controller`
/// (built for the experiment's robots), for `experiment_steps` steps of
/// experiment: [`Cycle::begin`], [`Cycle::run_experiment`],
/// [`Cycle::finish`]. `physical` drives the fleet's physical robots (the
/// robots of kind `physical`, in slot order: it is attached to them first,
/// and stops them at the end). Updates the fleet (poses, cells, service,
/// pads; a physical robot's charge as it last reported it) and hands every
/// step to `sink`. Returns the outcome and the physical fleet back.
///
/// # Errors
/// The cycle's scene does not make a twin (bad `[safety]` settings), or
/// the physical fleet cannot drive the chosen physical robots.
#[allow(clippy::too_many_arguments)]
pub fn run_cycle(
    fleet: &mut Fleet,
    experiment: &Scene,
    mut controller: Box<dyn Controller>,
    chosen: &[usize],
    experiment_steps: u64,
    faults: &CycleFaults,
    settings: &CycleSettings,
    seed: u64,
    physical: Option<Box<dyn PhysicalFleet>>,
    sink: &mut dyn FnMut(&StepRecord),
) -> Result<(CycleOutcome, Option<Box<dyn PhysicalFleet>>), TwinError> {
    let mut cycle = Cycle::begin(
        fleet, experiment, chosen, faults, settings, seed, physical, sink,
    )?;
    cycle.run_experiment(controller.as_mut(), experiment_steps, sink);
    Ok(cycle.finish(fleet, sink))
}

/// One maintenance cycle in its parts, for a caller that drives the
/// experiment itself (a script): [`begin`](Self::begin) builds the cycle's
/// twin and drives the robots from their pads to the experiment's initial
/// conditions; the experiment's steps follow
/// ([`experiment_step`](Self::experiment_step)); [`finish`](Self::finish)
/// returns the robots to free pads and docks them.
pub struct Cycle {
    run: Run,
    rest: Plan,
}

/// What a cycle keeps besides its run.
#[derive(Debug, Clone)]
struct Plan {
    /// The experiment's initial conditions, robot by robot.
    goals: Vec<[f64; 3]>,
    faults: CycleFaults,
    settings: CycleSettings,
    seed: u64,
    drive_in_steps: u64,
    drive_in_done: bool,
    /// Step and time the experiment started at.
    start: (u64, f64),
    experiment_steps: u64,
}

/// A cycle whose twin was handed out ([`Cycle::into_parts`]), to take it
/// back for the return ([`CycleRest::resume`]).
pub struct CycleRest {
    watch: Watch,
    chosen: Vec<usize>,
    events: Vec<CycleEvent>,
    samples: Vec<(f64, Vec<f64>)>,
    next_sample_s: f64,
    trace_every_s: f64,
    plan: Plan,
}

impl CycleRest {
    /// Twin step and time (s) at which the experiment started.
    #[must_use]
    pub fn experiment_start(&self) -> (u64, f64) {
        self.plan.start
    }

    /// The cycle again with its `twin` (stepped meanwhile by the caller:
    /// those steps were not watched, and the battery trace misses them).
    #[must_use]
    pub fn resume(mut self, twin: Twin) -> Cycle {
        // The caller's steps were the experiment's.
        self.plan.experiment_steps = twin.steps_done().saturating_sub(self.plan.start.0);
        Cycle {
            run: Run {
                twin,
                watch: self.watch,
                chosen: self.chosen,
                noticed: Vec::new(),
                events: self.events,
                samples: self.samples,
                next_sample_s: self.next_sample_s,
                trace_every_s: self.trace_every_s,
                commands: Vec::new(),
            },
            rest: self.plan,
        }
    }
}

impl Cycle {
    /// Builds the cycle's twin (the experiment's world with the fleet's
    /// robots `chosen` at their pads, the others as obstacles) and attaches
    /// `physical` to the chosen physical robots; nothing has moved yet.
    ///
    /// # Errors
    /// As [`run_cycle`].
    pub fn new(
        fleet: &Fleet,
        experiment: &Scene,
        chosen: &[usize],
        faults: &CycleFaults,
        settings: &CycleSettings,
        seed: u64,
        physical: Option<Box<dyn PhysicalFleet>>,
    ) -> Result<Self, TwinError> {
        let k = chosen.len();
        // Every other robot stands where it is: on its pad, or wherever it
        // stopped when it dropped out (a frozen robot stays in the arena
        // until an operator takes it away).
        let resting: Vec<usize> = (0..fleet.robots.len())
            .filter(|i| !chosen.contains(i))
            .collect();
        let scene = cycle_scene(experiment, fleet, chosen, &resting);
        let mut twin = Twin::with_controller(&scene, Box::new(Still), seed)?;
        if let Some(mut p) = physical {
            let ids: Vec<RobotId> = scene
                .robots
                .iter()
                .filter(|r| r.kind == RobotKind::Physical)
                .map(|r| r.id)
                .collect();
            p.attach(&ids).map_err(TwinError::Fleet)?;
            twin = twin.with_fleet(p);
        }
        for (j, &i) in chosen.iter().enumerate() {
            twin.set_battery_cell(j, fleet.batteries.cell(i).clone());
        }
        let drive_in_s = steps_s(settings.drive_in_limit_s, scene.dt_s);
        let freeze_at_s = (0..k)
            .map(|j| {
                faults
                    .freeze_after_s
                    .get(j)
                    .copied()
                    .flatten()
                    .map(|t| drive_in_s + t)
            })
            .collect();
        let run = Run {
            twin,
            watch: Watch::new(freeze_at_s, settings.heartbeat_timeout_s),
            chosen: chosen.to_vec(),
            noticed: Vec::new(),
            events: Vec::new(),
            samples: Vec::new(),
            next_sample_s: 0.0,
            trace_every_s: settings.trace_every_s,
            commands: Vec::new(),
        };
        Ok(Self {
            run,
            rest: Plan {
                goals: experiment.robots.iter().map(|r| r.pose).collect(),
                faults: faults.clone(),
                settings: *settings,
                seed,
                drive_in_steps: 0,
                drive_in_done: false,
                start: (0, 0.0),
                experiment_steps: 0,
            },
        })
    }

    /// The drive-in: the robots drive from their pads to the experiment's
    /// initial conditions; those there early wait until the drive-in's
    /// time limit, when the experiment starts (or, with
    /// `start_on_arrival`, the experiment starts once all are there).
    /// Every step goes to `sink`.
    pub fn drive_in(&mut self, sink: &mut dyn FnMut(&StepRecord)) {
        let (run, plan) = (&mut self.run, &mut self.rest);
        let settings = plan.settings;
        let dt_s = run.dt_s();
        let drive_in_s = steps_s(settings.drive_in_limit_s, dt_s);
        let goals = plan.goals.iter().map(|p| Some(*p)).collect();
        let mut drive = DriveIn::new(goals, settings.drive, plan.seed ^ 0xD21E);
        let (steps, done) = run.phase(&mut drive, settings.drive_in_limit_s, sink);
        // The experiment starts at the drive-in's time limit whatever
        // happened (so injected freezes land in the experiment): robots
        // that arrived early wait still. A single run starts once all are
        // there, if asked.
        if !(settings.start_on_arrival && done) {
            let mut hold = Hold {
                steps: ((drive_in_s / dt_s).round() as u64).saturating_sub(steps),
            };
            let _ = run.phase(&mut hold, f64::INFINITY, sink);
        }
        plan.drive_in_steps = steps;
        plan.drive_in_done = done;
        plan.start = (run.twin.steps_done(), run.now_s());
    }

    /// [`new`](Self::new), then [`drive_in`](Self::drive_in).
    ///
    /// # Errors
    /// As [`run_cycle`].
    #[allow(clippy::too_many_arguments)]
    pub fn begin(
        fleet: &Fleet,
        experiment: &Scene,
        chosen: &[usize],
        faults: &CycleFaults,
        settings: &CycleSettings,
        seed: u64,
        physical: Option<Box<dyn PhysicalFleet>>,
        sink: &mut dyn FnMut(&StepRecord),
    ) -> Result<Self, TwinError> {
        let mut cycle = Self::new(fleet, experiment, chosen, faults, settings, seed, physical)?;
        cycle.drive_in(sink);
        Ok(cycle)
    }

    /// Hands out the cycle's twin, for a caller that steps the experiment
    /// itself; [`CycleRest::resume`] takes it back for the return.
    #[must_use]
    pub fn into_parts(self) -> (Twin, CycleRest) {
        let Run {
            twin,
            watch,
            chosen,
            events,
            samples,
            next_sample_s,
            trace_every_s,
            ..
        } = self.run;
        (
            twin,
            CycleRest {
                watch,
                chosen,
                events,
                samples,
                next_sample_s,
                trace_every_s,
                plan: self.rest,
            },
        )
    }

    /// The cycle's twin (its clock counts from the drive-in's start).
    #[must_use]
    pub fn twin(&self) -> &Twin {
        &self.run.twin
    }

    /// The cycle's twin, to observe it (stepping it directly bypasses the
    /// cycle's watch: use [`experiment_step`](Self::experiment_step)).
    pub fn twin_mut(&mut self) -> &mut Twin {
        &mut self.run.twin
    }

    /// Whether every robot reached its initial conditions.
    #[must_use]
    pub fn drive_in_done(&self) -> bool {
        self.rest.drive_in_done
    }

    /// Twin step and time (s) at which the experiment started.
    #[must_use]
    pub fn experiment_start(&self) -> (u64, f64) {
        self.rest.start
    }

    /// One step of the experiment with `commands` (checked as the
    /// experiment's): robots that dropped out (frozen, flat) get none.
    pub fn experiment_step(
        &mut self,
        mut commands: Commands,
        sink: &mut dyn FnMut(&StepRecord),
    ) -> &StepRecord {
        for (j, u) in commands.values.iter_mut().enumerate() {
            if self.run.watch.is_out(j) {
                *u = [0.0, 0.0];
            }
        }
        self.run.step(commands, true, None, sink);
        self.rest.experiment_steps += 1;
        self.run.twin.record()
    }

    /// `steps` steps of the experiment with its `controller`, which sees
    /// the experiment's clock (from zero at its start).
    pub fn run_experiment(
        &mut self,
        controller: &mut dyn Controller,
        steps: u64,
        sink: &mut dyn FnMut(&StepRecord),
    ) {
        let (k0, t0) = self.rest.start;
        for _ in 0..steps {
            let obs = self.run.twin.observe();
            let shifted = Observation {
                step: obs.step - k0,
                time_s: obs.time_s - t0,
                ..obs
            };
            let commands = controller.command(&shifted);
            let _ = self.experiment_step(commands, sink);
        }
    }

    /// The return to free pads and the docking, then the fleet takes its
    /// robots back: their poses, cells (a physical robot's as it last
    /// reported it) and service. Stops the physical robots; returns the
    /// outcome and the physical fleet.
    pub fn finish(
        self,
        fleet: &mut Fleet,
        sink: &mut dyn FnMut(&StepRecord),
    ) -> (CycleOutcome, Option<Box<dyn PhysicalFleet>>) {
        let end = self.finish_with_twin(fleet, sink);
        (end.outcome, end.physical)
    }

    /// [`finish`](Self::finish), keeping the cycle's twin (its summary
    /// covers the whole cycle).
    pub fn finish_with_twin(
        mut self,
        fleet: &mut Fleet,
        sink: &mut dyn FnMut(&StepRecord),
    ) -> CycleEnd {
        let run = &mut self.run;
        let experiment_end = run.twin.steps_done();
        let plan = &self.rest;
        let outcomes = return_to_pads(run, fleet, &plan.faults, &plan.settings, plan.seed, sink);
        let return_steps = run.twin.steps_done() - experiment_end;

        let summary = run.twin.summary();
        let poses = run.twin.poses();
        let reported = run.twin.record().battery.clone();
        let mut robots = Vec::with_capacity(run.chosen.len());
        for (j, &i) in run.chosen.iter().enumerate() {
            match (run.twin.batteries(), reported.get(j)) {
                // A physical robot's battery is what it last reported.
                (_, Some(b)) if fleet.robots[i].kind == RobotKind::Physical => {
                    if b.reported {
                        fleet.batteries.set_cell(i, Cell::new(b.soc));
                    }
                }
                (Some(b), _) => fleet.batteries.set_cell(i, b.cell(j).clone()),
                (None, _) => {}
            }
            fleet.robots[i].pose = poses[j];
            let (outcome, rounds) = outcomes[j];
            fleet.robots[i].service = match outcome {
                RobotOutcome::Docked { pad } => Service::OnPad { pad },
                RobotOutcome::Out { reason } => Service::Out {
                    reason,
                    since_s: run.now_s(),
                },
            };
            robots.push(CycleRobot {
                robot: i,
                outcome,
                dock_rounds: rounds,
            });
        }
        let duration_s = run.now_s();
        // The physical robots stop on their pads; the next cycle's twin
        // numbers its steps from zero again.
        run.twin.finish();
        let physical = run.twin.take_fleet();
        let run = self.run;
        CycleEnd {
            outcome: CycleOutcome {
                robots,
                drive_in_steps: self.rest.drive_in_steps,
                experiment_steps: self.rest.experiment_steps,
                return_steps,
                drive_in_done: self.rest.drive_in_done,
                duration_s,
                damage_j: summary.damage_j,
                min_pair_distance_m: summary.min_pair_distance_m,
                too_close_steps: summary.checks.too_close_steps,
                events: run.events,
                samples: run.samples,
            },
            physical,
            twin: run.twin,
        }
    }
}

/// How a cycle ended: its outcome, the physical fleet back, and its twin.
pub struct CycleEnd {
    pub outcome: CycleOutcome,
    pub physical: Option<Box<dyn PhysicalFleet>>,
    pub twin: Twin,
}

/// `limit_s` rounded up to whole steps of `dt_s` (s).
fn steps_s(limit_s: f64, dt_s: f64) -> f64 {
    (limit_s / dt_s).ceil() * dt_s
}

/// The return: docking rounds until every robot charges or the retries
/// run out. Returns each robot's outcome and the rounds it took.
fn return_to_pads(
    run: &mut Run,
    fleet: &mut Fleet,
    faults: &CycleFaults,
    settings: &CycleSettings,
    seed: u64,
    sink: &mut dyn FnMut(&StepRecord),
) -> Vec<(RobotOutcome, u32)> {
    let k = run.chosen.len();
    let mut outcome: Vec<Option<(RobotOutcome, u32)>> = vec![None; k];
    let mut pad_of: Vec<Option<usize>> = vec![None; k];
    let mut taken = vec![false; fleet.pads().len()];
    for r in &fleet.robots {
        if let Service::OnPad { pad } = r.service
            && !run.chosen.iter().any(|&i| fleet.robots[i].id == r.id)
        {
            taken[pad] = true;
        }
    }
    for round in 0..=settings.dock_retries {
        for (j, o) in outcome.iter_mut().enumerate() {
            if o.is_none() && run.watch.is_out(j) {
                *o = Some((out_reason(&run.watch, j), round));
            }
        }
        let todo: Vec<usize> = (0..k).filter(|&j| outcome[j].is_none()).collect();
        if todo.is_empty() {
            break;
        }
        // Pads for those without one: nearest free pad first, greedily.
        let poses = run.twin.poses();
        loop {
            let mut best: Option<(f64, usize, usize)> = None;
            for &j in todo.iter().filter(|&&j| pad_of[j].is_none()) {
                for (p, pad) in fleet.pads().iter().enumerate() {
                    if taken[p] || fleet.pad_out_of_service[p] {
                        continue;
                    }
                    let d = (poses[j][0] - pad.position[0]).hypot(poses[j][1] - pad.position[1]);
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, j, p));
                    }
                }
            }
            let Some((_, j, p)) = best else { break };
            pad_of[j] = Some(p);
            taken[p] = true;
        }
        let mut targets = vec![None; k];
        for &j in &todo {
            let Some(p) = pad_of[j] else { continue };
            let pad = fleet.pads()[p];
            let mut pose = pad.pose();
            if round == 0 && faults.miss.get(j).copied().unwrap_or(false) {
                let (s, c) = pose[2].sin_cos();
                pose[0] -= settings.miss_offset_m * s;
                pose[1] += settings.miss_offset_m * c;
            }
            if round == 0 && faults.pad_fails.get(j).copied().unwrap_or(false) {
                fleet.batteries.set_pad_faulty(p, true);
                if let Some(b) = run.twin.batteries_mut() {
                    b.set_pad_faulty(p, true);
                }
            }
            targets[j] = Some(pose);
        }
        if targets.iter().all(Option::is_none) {
            break;
        }
        let mut docking = Docking::new(targets, settings.dock, seed ^ (0xD0C0 + u64::from(round)));
        let _ = run.phase(&mut docking, settings.dock_limit_s, sink);
        let mut hold = Hold {
            steps: (settings.settle_s / run.dt_s()).ceil() as u64,
        };
        let _ = run.phase(&mut hold, f64::INFINITY, sink);
        for &j in &todo {
            if run.watch.is_out(j) {
                outcome[j] = Some((out_reason(&run.watch, j), round + 1));
                continue;
            }
            let Some(p) = pad_of[j] else { continue };
            let charger = run.twin.record().battery.get(j).map(|b| b.charger);
            let reached = docking.stage(j) == DockStage::Docked;
            match charger {
                Some(c)
                    if reached && c.on_pad() && c != twin_core::battery::ChargerState::Fault =>
                {
                    outcome[j] = Some((RobotOutcome::Docked { pad: p }, round + 1));
                }
                Some(twin_core::battery::ChargerState::Fault) => {
                    fleet.pad_out_of_service[p] = true;
                    pad_of[j] = None;
                    run.event(
                        j,
                        format!(
                            "charging failed on pad {p}: pad out of service, docking elsewhere"
                        ),
                    );
                }
                _ if reached => {
                    run.event(j, format!("docked off pad {p} (no power): docking again"));
                }
                _ => {
                    run.event(j, format!("did not reach pad {p} in time: docking again"));
                }
            }
        }
    }
    (0..k)
        .map(|j| {
            outcome[j].unwrap_or_else(|| {
                if run.watch.is_out(j) {
                    (out_reason(&run.watch, j), settings.dock_retries + 1)
                } else {
                    (
                        RobotOutcome::Out {
                            reason: OutReason::DockingFailed,
                        },
                        settings.dock_retries + 1,
                    )
                }
            })
        })
        .collect()
}

fn out_reason(watch: &Watch, j: usize) -> RobotOutcome {
    RobotOutcome::Out {
        reason: if watch.is_frozen(j) {
            OutReason::Froze
        } else {
            OutReason::CutOff
        },
    }
}
