//! One script run, seen from the twin: the link's state machine.
//!
//! [`serve`] answers the script's messages over a socket until the script
//! says goodbye, the link closes, a limit is reached or the script breaks
//! the protocol. Every `step()` of the script is one pass of the twin's
//! pipeline ([`Twin::step_with`]): its commands go through the safety
//! stage, then actuate, physics and score. Whatever happens, the session
//! ends with an [`Ending`] that says why, and the twin as far as it got.

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;
use twin_core::checks::ApiGeneration;
use twin_core::control::{Commands, Controller, Observation};
use twin_core::pipeline::{Fleet as PhysicalFleet, SafetyLayer, StepOptions, StepRecord, Twin};
use twin_core::scene::{RobotKind, Scene};
use twin_maint::cycle::{Cycle, CycleFaults, CycleRest, CycleSettings};
use twin_maint::fleet::{Fleet, cycle_scene};
use twin_maint::single::{CycleReport, experiment_fleet};

use crate::protocol::{
    End, Figure, FrameReader, FromChild, Init, Obs, ObservedRobot, PROTOCOL_VERSION, Polled,
    ProtocolError, Ready, ToChild, Welcome, write_message,
};
use crate::solve::Solver;
use crate::world::{RPS_BOUNDARIES, World};

/// The testbed's limit on robots in simulation.
pub const MAX_ROBOTS: usize = 50;

/// How a session runs.
#[derive(Debug, Clone)]
pub struct SessionOptions {
    pub api: ApiGeneration,
    pub world: World,
    /// The run's name (the script's file stem).
    pub name: String,
    pub seed: u64,
    /// Robots the experiment declares; a script asking for another number
    /// is refused (the testbed's MismatchingNumbers).
    pub declared_robots: Option<usize>,
    /// The experiment's declared duration (s).
    pub duration_s: f64,
    /// Most robots a script may ask for.
    pub max_robots: usize,
    /// Steps allowed: the testbed's verifier rejects more than 1.5 x the
    /// declared duration (ExceededDuration); the step past it ends the run.
    pub iteration_cap: Option<u64>,
    /// Wall-clock limit of the whole session.
    pub wall_clock_limit: Option<Duration>,
    /// Pace steps at the time step (as `sim_in_real_time` does on the testbed).
    pub real_time: bool,
    /// Force the barrier certificates on or off (`None`: the world's setting).
    pub barriers: Option<bool>,
    /// Run the experiment as a maintenance cycle: the robots start on
    /// charging pads and drive to the script's initial conditions before
    /// its first observation, and return to free pads and dock after it
    /// ends (twin-maint's cycle). The script sees its own clock, from zero.
    pub cycle: bool,
    /// The script's robots that are physical: the observer's
    /// [`fleet`](Observer::fleet) drives them (a mixed experiment); the rest
    /// are simulated.
    pub physical: PhysicalRobots,
}

/// Which of a script's robots are physical.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum PhysicalRobots {
    /// None: every robot is simulated.
    #[default]
    None,
    /// Every robot the script creates, as on the testbed.
    All,
    /// These robots (the script's ids, 0 to N - 1).
    Only(Vec<u32>),
}

impl PhysicalRobots {
    /// The ids of `n` robots that are physical; an error naming an id the
    /// script does not create.
    pub fn ids(&self, n: u32) -> Result<Vec<u32>, String> {
        match self {
            PhysicalRobots::None => Ok(Vec::new()),
            PhysicalRobots::All => Ok((0..n).collect()),
            PhysicalRobots::Only(ids) => match ids.iter().find(|&&id| id >= n) {
                Some(id) => Err(format!(
                    "physical robot {id} named, but the script creates {n} robots (ids 0 to {})",
                    n - 1
                )),
                None => Ok(ids.clone()),
            },
        }
    }
}

impl SessionOptions {
    /// Options for a script of `api` in `world`, with the testbed's limits
    /// for a declared `duration_s`.
    #[must_use]
    pub fn new(api: ApiGeneration, world: World, name: &str, seed: u64, duration_s: f64) -> Self {
        let dt = world.scene.dt_s;
        Self {
            api,
            world,
            name: name.to_string(),
            seed,
            declared_robots: None,
            duration_s,
            max_robots: MAX_ROBOTS,
            iteration_cap: Some((1.5 * duration_s / dt).floor() as u64),
            wall_clock_limit: Some(Duration::from_secs(900)),
            real_time: false,
            barriers: None,
            cycle: false,
            physical: PhysicalRobots::None,
        }
    }
}

/// Hooks into a session: recorders, progress.
pub trait Observer {
    /// The robots are placed and the twin is built: start recording.
    fn started(&mut self, _scene: &Scene, _twin: &Twin) -> Result<(), String> {
        Ok(())
    }
    /// A step was taken.
    fn step(&mut self, _record: &StepRecord) -> Result<(), String> {
        Ok(())
    }
    /// The script sent its figure.
    fn figure(&mut self, _figure: &Figure) {}
    /// The scene has physical robots ([`SessionOptions::physical`]): the fleet
    /// that drives them, ready (its robots registered and tracked). `Ok(None)`:
    /// there is none; the session refuses the script. An error is refused
    /// with its message.
    fn fleet(&mut self, _scene: &Scene) -> Result<Option<Box<dyn PhysicalFleet>>, String> {
        Ok(None)
    }
}

/// An observer that does nothing.
pub struct Quiet;
impl Observer for Quiet {}

/// Why a session ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Ending {
    /// The script finished and said goodbye (`reason` is `exit` or
    /// `exception`, with the exception's message).
    Finished { reason: String, message: String },
    /// The link closed without a goodbye: the script crashed, called
    /// `os._exit`, or was killed.
    Closed,
    /// The script stepped past the iteration cap.
    IterationCap { iterations: u64 },
    /// The session ran past its wall-clock limit.
    WallClock { limit_s: f64 },
    /// The script broke the protocol (malformed or out-of-order message).
    Protocol { message: String },
    /// The session was stopped from outside (an output limit, a signal).
    Stopped { message: String },
    /// A recorder failed.
    Recorder { message: String },
}

impl Ending {
    /// Whether the script ran to its own end.
    #[must_use]
    pub fn is_normal(&self) -> bool {
        matches!(self, Ending::Finished { reason, .. } if reason == "exit")
    }
}

/// What a session did.
pub struct SessionOutcome {
    pub ending: Ending,
    /// The twin, once the script created its `Robotarium` (for the summary).
    pub twin: Option<Twin>,
    /// The scene of the run, likewise.
    pub scene: Option<Scene>,
    /// `step()` calls answered.
    pub iterations: u64,
    /// The script asked for the verdict (`debug()` / `call_at_scripts_end()`).
    pub verdict_requested: bool,
    /// Requests the twin refused, with its message (e.g. too many robots).
    pub refusals: Vec<String>,
    /// Barrier and QP requests answered, and the time they took (s).
    pub solves: u64,
    pub solve_time_s: f64,
    /// Steps the twin took after the script ended to stop the robots.
    pub stop_steps: u64,
    /// With [`SessionOptions::cycle`]: what the maintenance cycle did.
    pub cycle: Option<CycleReport>,
}

/// The link's commands to the twin never reach a controller: the session
/// steps with [`Twin::step_with`].
struct ScriptDriven;
impl Controller for ScriptDriven {
    fn command(&mut self, _: &Observation<'_>) -> Commands {
        Commands::unicycle(Vec::new())
    }
}

/// Serves one script over `stream` until it ends; `stop` ends the session
/// from outside.
pub fn serve(
    stream: UnixStream,
    options: &SessionOptions,
    observer: &mut dyn Observer,
    stop: &AtomicBool,
) -> SessionOutcome {
    let mut s = Session {
        stream,
        options,
        reader: FrameReader::default(),
        out: Vec::new(),
        solver: Solver::default(),
        hello: false,
        started: Instant::now(),
        outcome: SessionOutcome {
            ending: Ending::Closed,
            twin: None,
            scene: None,
            iterations: 0,
            verdict_requested: false,
            refusals: Vec::new(),
            solves: 0,
            solve_time_s: 0.0,
            stop_steps: 0,
            cycle: None,
        },
        cycle: None,
    };
    let ending = s.run(observer, stop);
    match (s.outcome.twin.take(), s.cycle.take()) {
        // The robots return to free pads and dock (recorded, not checked).
        (Some(twin), Some((rest, mut fleet))) => {
            let mut sink = |r: &StepRecord| {
                let _ = observer.step(r);
            };
            let end = rest.resume(twin).finish_with_twin(&mut fleet, &mut sink);
            s.outcome.cycle = Some(CycleReport::new(&end.outcome, &fleet));
            s.outcome.twin = Some(end.twin);
        }
        (Some(mut twin), None) => {
            s.outcome.stop_steps = stop_robots(&mut twin, observer);
            twin.finish();
            s.outcome.twin = Some(twin);
        }
        (None, _) => {}
    }
    s.outcome.ending = ending;
    s.outcome
}

/// Most steps the twin takes to stop the robots after the script ends:
/// 0.5 s, the time a testbed robot runs on without commands.
pub const STOP_STEPS: u64 = 15;

/// Brakes every robot to a stop with zero commands (steps that are
/// recorded but neither checked nor counted as the script's); returns the
/// steps taken.
fn stop_robots(twin: &mut Twin, observer: &mut dyn Observer) -> u64 {
    let n = twin.scene().robots.len();
    for k in 0..STOP_STEPS {
        let moving = (0..n).any(|i| speed(twin, i) > 1e-3);
        if !moving {
            return k;
        }
        let record = twin.step_with(
            Commands::unicycle(vec![[0.0, 0.0]; n]),
            StepOptions {
                checked: false,
                counted: false,
                control_time_s: 0.0,
                safety: SafetyLayer::Scene,
            },
        );
        if observer.step(record).is_err() {
            return k + 1;
        }
    }
    STOP_STEPS
}

/// Robot `i`'s speed at the end of the last step (m/s).
fn speed(twin: &Twin, i: usize) -> f64 {
    let v = twin.velocity(i);
    v[0].hypot(v[1])
}

struct Session<'a> {
    stream: UnixStream,
    options: &'a SessionOptions,
    reader: FrameReader,
    out: Vec<u8>,
    solver: Solver,
    hello: bool,
    started: Instant,
    outcome: SessionOutcome,
    /// With a maintenance cycle: its rest while the script steps the twin,
    /// and the robots' fleet.
    cycle: Option<(CycleRest, Fleet)>,
}

/// Ends the session loop with an ending.
type Flow = Result<(), Ending>;

impl Session<'_> {
    fn run(&mut self, observer: &mut dyn Observer, stop: &AtomicBool) -> Ending {
        // Short read timeouts, so limits and `stop` are looked at even when
        // the script is silent.
        let _ = self
            .stream
            .set_read_timeout(Some(Duration::from_millis(50)));
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ending::Stopped {
                    message: "stopped by the twin".into(),
                };
            }
            if let Some(limit) = self.options.wall_clock_limit
                && self.started.elapsed() > limit
            {
                let ending = Ending::WallClock {
                    limit_s: limit.as_secs_f64(),
                };
                self.end("wall_clock", &describe(&ending));
                return ending;
            }
            let msg = match self.reader.poll(&mut self.stream) {
                Ok(Polled::Message(m)) => m,
                Ok(Polled::Pending) => continue,
                Ok(Polled::Closed) => return Ending::Closed,
                Err(ProtocolError::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::ConnectionReset | std::io::ErrorKind::BrokenPipe
                    ) =>
                {
                    return Ending::Closed;
                }
                Err(e) => return self.protocol_error(e.to_string()),
            };
            if let Err(ending) = self.handle(msg, observer) {
                return ending;
            }
        }
    }

    fn handle(&mut self, msg: FromChild, observer: &mut dyn Observer) -> Flow {
        if !self.hello && !matches!(msg, FromChild::Hello(_)) {
            return Err(self.protocol_error(format!("{} before HELLO", msg.name())));
        }
        match msg {
            FromChild::Hello(h) => {
                if self.hello {
                    return Err(self.protocol_error("a second HELLO".into()));
                }
                if h.protocol != PROTOCOL_VERSION {
                    return Err(self.protocol_error(format!(
                        "the package speaks protocol {}, the twin {PROTOCOL_VERSION}: use the package this twin ships",
                        h.protocol
                    )));
                }
                if h.api != self.options.api.name() {
                    return Err(self.protocol_error(format!(
                        "the package runs the {} API but this run is {}",
                        h.api, self.options.api
                    )));
                }
                self.hello = true;
                let o = self.options;
                self.send(&ToChild::Welcome(Welcome {
                    protocol: PROTOCOL_VERSION,
                    api: o.api.name().into(),
                    twin: env!("CARGO_PKG_VERSION").into(),
                    dt_s: o.world.scene.dt_s,
                    seed: o.seed,
                    boundaries: RPS_BOUNDARIES,
                    max_robots: o.max_robots,
                    declared_robots: o.declared_robots,
                    iteration_cap: o.iteration_cap,
                }))
            }
            FromChild::Init(init) => self.init(&init, observer),
            FromChild::Step(step) => {
                let Some(twin) = &mut self.outcome.twin else {
                    return Err(self.protocol_error("STEP before INIT".into()));
                };
                let n = twin.scene().robots.len();
                if step.commands.len() != n {
                    return Err(self.protocol_error(format!(
                        "STEP with {} commands for {n} robots",
                        step.commands.len()
                    )));
                }
                let want = self.outcome.iterations + 1;
                if step.iteration != want {
                    return Err(self.protocol_error(format!(
                        "STEP {} out of order (expected {want})",
                        step.iteration
                    )));
                }
                let record = twin.step_with(
                    Commands::unicycle(step.commands),
                    StepOptions {
                        checked: !step.initializing,
                        counted: true,
                        control_time_s: 0.0,
                        // V2's drive-in from the charger slots runs under
                        // the testbed's own certificates, as rps's does
                        // (its default unicycle barrier), not the world's.
                        safety: if step.initializing {
                            SafetyLayer::Testbed
                        } else {
                            SafetyLayer::Scene
                        },
                    },
                );
                self.outcome.iterations = want;
                if let Err(message) = observer.step(record) {
                    let ending = Ending::Recorder { message };
                    self.end("recorder", &describe(&ending));
                    return Err(ending);
                }
                if let Some(cap) = self.options.iteration_cap
                    && want > cap
                {
                    let ending = Ending::IterationCap { iterations: want };
                    self.end("iteration_cap", &describe(&ending));
                    return Err(ending);
                }
                if self.options.real_time {
                    let due = Duration::from_secs_f64(want as f64 * twin.scene().dt_s);
                    if let Some(wait) = due.checked_sub(self.started.elapsed()) {
                        std::thread::sleep(wait);
                    }
                }
                self.observe()
            }
            FromChild::Barrier(req) => {
                let sol = self.solver.barrier(&req);
                self.outcome.solves += 1;
                self.outcome.solve_time_s += sol.solve_time_s;
                let commands = sol.x.chunks(2).map(|c| [c[0], c[1]]).collect();
                self.send(&ToChild::BarrierResult {
                    status: sol.status,
                    commands,
                    solve_time_s: sol.solve_time_s,
                })
            }
            FromChild::Qp(req) => {
                let sol = self.solver.qp(&req);
                self.outcome.solves += 1;
                self.outcome.solve_time_s += sol.solve_time_s;
                self.send(&ToChild::QpResult {
                    status: sol.status,
                    x: sol.x,
                })
            }
            FromChild::Verdict => {
                self.outcome.verdict_requested = true;
                let (counts, dt) = match &self.outcome.twin {
                    Some(t) => (t.check_counts(), t.scene().dt_s),
                    None => (Default::default(), self.options.world.scene.dt_s),
                };
                let verdict = counts.verdict(self.options.api, dt);
                let value = serde_json::json!({
                    "text": verdict.text,
                    "iterations": counts.iterations,
                    "passed": verdict.passed,
                    "errors": verdict.errors,
                    "warnings": verdict.warnings,
                });
                self.send(&ToChild::Verdict(value))
            }
            FromChild::Figure(fig) => {
                observer.figure(&fig);
                Ok(())
            }
            FromChild::Bye(bye) => Err(Ending::Finished {
                reason: bye.reason,
                message: bye.message,
            }),
        }
    }

    fn init(&mut self, init: &Init, observer: &mut dyn Observer) -> Flow {
        if self.outcome.twin.is_some() {
            return self.refuse("a script may create only one Robotarium".into());
        }
        let o = self.options;
        let n = init.number_of_robots;
        if n < 1 || n as usize > o.max_robots {
            return self.refuse(format!(
                "the twin runs 1 to {} robots; the script asked for {n}",
                o.max_robots
            ));
        }
        if let Some(declared) = o.declared_robots
            && declared != n as usize
        {
            return self.refuse(format!(
                "MismatchingNumbers: the experiment declares {declared} robots but the script creates {n}"
            ));
        }
        if init.poses.len() != n as usize {
            return Err(self.protocol_error(format!(
                "INIT for {n} robots with {} poses",
                init.poses.len()
            )));
        }
        if init.poses.iter().flatten().any(|v| !v.is_finite()) {
            return self.refuse("the robots' starting poses must be finite numbers".into());
        }
        let mut scene = match o.world.compose(&o.name, o.duration_s, init) {
            Ok(s) => s,
            Err(message) => return self.refuse(message),
        };
        if let Some(on) = o.barriers {
            scene.safety.enabled = on;
        }
        let physical = match o.physical.ids(n as u32) {
            Ok(ids) => ids,
            Err(message) => return self.refuse(message),
        };
        for r in &mut scene.robots {
            if physical.contains(&r.id.get()) {
                r.kind = RobotKind::Physical;
            }
        }
        let twin = if o.cycle {
            match self.drive_in(&scene, observer) {
                Ok(twin) => twin,
                Err(Ok(message)) => return self.refuse(message),
                Err(Err(ending)) => return Err(ending),
            }
        } else {
            let mut twin = match Twin::with_controller(&scene, Box::new(ScriptDriven), o.seed) {
                Ok(t) => t,
                Err(e) => return self.refuse(e.to_string()),
            };
            if !physical.is_empty() {
                match observer.fleet(&scene) {
                    Ok(Some(fleet)) => twin = twin.with_fleet(fleet),
                    Ok(None) => {
                        return self.refuse(
                            "the script's robots are physical, but no bridge drives them".into(),
                        );
                    }
                    Err(message) => return self.refuse(message),
                }
            }
            if let Err(message) = observer.started(&scene, &twin) {
                let ending = Ending::Recorder { message };
                self.end("recorder", &describe(&ending));
                return Err(ending);
            }
            twin
        };
        let ids = scene.robots.iter().map(|r| r.id).collect();
        self.outcome.twin = Some(twin);
        self.outcome.scene = Some(scene);
        self.send(&ToChild::Ready(Ready {
            number_of_robots: n as usize,
            robot_ids: ids,
        }))?;
        self.observe()
    }

    /// The maintenance cycle's start: the robots on charging pads drive to
    /// the script's initial conditions (recorded); returns the twin, the
    /// robots there. `Err(Ok(message))`: the cycle cannot run (refused);
    /// `Err(Err(ending))`: the recorder failed.
    fn drive_in(
        &mut self,
        scene: &Scene,
        observer: &mut dyn Observer,
    ) -> Result<Twin, Result<String, Ending>> {
        let settings = CycleSettings {
            start_on_arrival: true,
            ..CycleSettings::default()
        };
        let fleet = experiment_fleet(scene, &settings).map_err(Ok)?;
        let chosen: Vec<usize> = (0..scene.robots.len()).collect();
        // Physical robots start on their pads too: the fleet that drives them is
        // asked for with the cycle's world (the robots on their pads, the pads).
        let physical = if scene.robots.iter().any(|r| r.kind == RobotKind::Physical) {
            let world = cycle_scene(scene, &fleet, &chosen, &[]);
            match observer.fleet(&world) {
                Ok(Some(physical)) => Some(physical),
                Ok(None) => {
                    return Err(Ok(
                        "the script's robots are physical, but no bridge drives them".into(),
                    ));
                }
                Err(message) => return Err(Ok(message)),
            }
        } else {
            None
        };
        let mut cycle = Cycle::new(
            &fleet,
            scene,
            &chosen,
            &CycleFaults::default(),
            &settings,
            self.options.seed,
            physical,
        )
        .map_err(|e| Ok(e.to_string()))?;
        let recorder_error = |session: &mut Self, message: String| {
            let ending = Ending::Recorder { message };
            session.end("recorder", &describe(&ending));
            Err(ending)
        };
        if let Err(message) = observer.started(cycle.twin().scene(), cycle.twin()) {
            return Err(recorder_error(self, message));
        }
        let mut failed = None;
        cycle.drive_in(&mut |r| {
            if failed.is_none()
                && let Err(m) = observer.step(r)
            {
                failed = Some(m);
            }
        });
        if let Some(message) = failed {
            return Err(recorder_error(self, message));
        }
        let (twin, rest) = cycle.into_parts();
        self.cycle = Some((rest, fleet));
        Ok(twin)
    }

    /// Senses the coming step and sends it to the script (on its own clock:
    /// a maintenance cycle's drive-in is not the script's).
    fn observe(&mut self) -> Flow {
        let (k0, t0) = self
            .cycle
            .as_ref()
            .map_or((0, 0.0), |(rest, _)| rest.experiment_start());
        let twin = self.outcome.twin.as_mut().expect("observe after INIT");
        let obs = twin.observe();
        let step = obs.step - k0;
        let time_s = obs.time_s - t0;
        let distances_m = (!obs.distances_m.is_empty()).then(|| {
            obs.distances_m
                .iter()
                .map(|row| row.map(|d| if d.is_finite() { d } else { -1.0 }))
                .collect()
        });
        let poses = obs.poses.to_vec();
        let record = twin.record();
        let robots = poses
            .iter()
            .zip(&record.velocities)
            .zip(&record.true_poses)
            .map(|((p, v), t)| {
                let (s, c) = t[2].sin_cos();
                ObservedRobot {
                    pose: *p,
                    speed: [v[0] * c + v[1] * s, v[2]],
                }
            })
            .collect();
        self.send(&ToChild::Obs(Obs {
            step,
            time_s,
            robots,
            distances_m,
        }))
    }

    fn send(&mut self, msg: &ToChild) -> Flow {
        match write_message(&mut self.stream, msg, &mut self.out).and_then(|()| self.stream.flush())
        {
            Ok(()) => Ok(()),
            // The script is gone: the read side sees it next.
            Err(_) => Err(Ending::Closed),
        }
    }

    /// Refuses a request: the script gets an ERROR (and raises it).
    fn refuse(&mut self, message: String) -> Flow {
        self.outcome.refusals.push(message.clone());
        self.send(&ToChild::Error(message))
    }

    /// Tells the script the run is over (best effort).
    fn end(&mut self, reason: &str, message: &str) {
        let _ = self.send(&ToChild::End(End {
            reason: reason.into(),
            message: message.into(),
        }));
    }

    fn protocol_error(&mut self, message: String) -> Ending {
        let ending = Ending::Protocol { message };
        self.end("protocol", &describe(&ending));
        ending
    }
}

/// The user-facing sentence for an ending.
#[must_use]
pub fn describe(ending: &Ending) -> String {
    match ending {
        Ending::Finished { reason, message } if reason == "exit" => {
            if message.is_empty() {
                "the script finished".into()
            } else {
                format!("the script finished: {message}")
            }
        }
        Ending::Finished { message, .. } => format!("the script raised an exception: {message}"),
        Ending::Closed => "the script's process ended without finishing (it crashed, was killed or called os._exit)".into(),
        Ending::IterationCap { iterations } => format!(
            "ExceededDuration: the script stepped {iterations} times, more than 1.5 x its declared duration allows; the twin stopped it"
        ),
        Ending::WallClock { limit_s } => format!(
            "the script ran longer than the wall-clock limit of {limit_s:.0} s; the twin stopped it"
        ),
        Ending::Protocol { message } => format!(
            "the script broke the twin's protocol ({message}); the twin stopped it"
        ),
        Ending::Stopped { message } => message.clone(),
        Ending::Recorder { message } => format!("recording failed: {message}"),
    }
}

#[cfg(test)]
mod tests;
