//! What the bridge knows, shared by the I/O thread and the caller: the robots,
//! their links and poses, the counters and the event log; and how it reacts to a
//! datagram, an observation or the passing of time. Every function takes `now`, so
//! the logic runs the same under a test's clock. Nothing here touches a socket:
//! what it sends goes into [`State::outbox`], in order, for the caller to send once
//! the lock is released.

use std::collections::{BTreeSet, HashMap};
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use firmware::protocol::HostConfig;
use firmware::{Command, MacAddress, Report};
use serde::Serialize;

use crate::config::{DriveLimits, FailsafeLimits};
use crate::events::{Condition, EventKind, EventLog};
use crate::latency::Histogram;
use crate::link::LinkHealth;
use crate::outbox::Outbox;
use crate::pose::{LatestPose, PoseKey, PoseObservation, SourceCounters};
use crate::registry::{Registry, RegistryEntry};

/// Failsafe stops repeat at this period while their cause lasts (a stop may be lost).
pub const STOP_REPEAT_S: f64 = 1.0 / 30.0;
/// Links the twin does not command are probed at most this often (s).
pub const IO_PROBE_FLOOR_S: f64 = 0.1;
/// The probes of the robots the twin commands go out this long after a step's
/// commands, not with them: by then the robots have taken their commands (100
/// emulated robots on loopback, 2 cores: p99 about 1.2 ms without probes, 2.1 ms
/// with a probe behind each batch), so a probe's datagram and its reply never hold a
/// command up.
pub const PROBES_AFTER_COMMANDS: Duration = Duration::from_millis(2);
/// The limits (msgType 4, 6) are re-sent this often, in case one was lost.
pub const LIMITS_REPEAT_S: f64 = 1.0;

/// Datagrams and messages the bridge handled, by outcome.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct BridgeCounters {
    /// Datagrams received on the robot socket.
    pub datagrams: u64,
    /// Dropped: not a valid report (the firmware's codec rejected it).
    pub malformed: u64,
    /// Dropped: a valid report from an address no registered robot uses.
    pub unknown_sender: u64,
    /// Dropped: a registration from a MAC not in the registry.
    pub unknown_mac: u64,
    /// Sends the OS refused (or commands that did not encode).
    pub send_failures: u64,
    /// Command batches dropped because a newer step was already sent.
    pub stale_commands: u64,
    /// Observations dropped because a newer one was held (reordered, repeated).
    pub stale_poses: u64,
    /// Observations of robots not in the registry.
    pub unknown_poses: u64,
}

/// One robot.
#[derive(Debug, Clone)]
pub(crate) struct RobotState {
    pub entry: RegistryEntry,
    pub addr: Option<SocketAddr>,
    pub attached: bool,
    pub link: LinkHealth,
    pub pose: Option<LatestPose>,
    pub condition: Condition,
    pub tracked_once: bool,
    pub lost_since: Option<Instant>,
    pub next_probe_at: Option<Instant>,
    pub next_limits_at: Option<Instant>,
    pub last_stop_at: Option<Instant>,
    /// The newest command sent `[v_mps, omega_radps]` (stops are `[0, 0]`).
    pub commanded: [f64; 2],
}

/// Everything shared.
pub(crate) struct State {
    pub start: Instant,
    pub failsafe: FailsafeLimits,
    pub limits: DriveLimits,
    /// msgType 44 as sent, less the per-robot ports.
    pub host: HostConfig,
    pub robots: Vec<RobotState>,
    pub by_addr: HashMap<SocketAddr, usize>,
    pub unknown_macs: BTreeSet<MacAddress>,
    pub events: EventLog,
    pub counters: BridgeCounters,
    pub pose_counters: SourceCounters,
    /// Every answered probe's round trip.
    pub rtt: Histogram,
    /// How long each robot datagram waited in the socket before it was read.
    pub reply_read_delay: Histogram,
    /// A run is on (first command until finish): the failsafes send stops.
    pub armed: bool,
    pub last_command_at: Option<Instant>,
    /// When the probes that follow the last step's commands are due to go out
    /// ([`PROBES_AFTER_COMMANDS`] after them); `None` once they went.
    pub probes_after_commands_at: Option<Instant>,
    pub last_step: Option<u64>,
    pub stalled_since: Option<Instant>,
    /// What was decided and not yet sent: sent after the lock is released.
    pub outbox: Outbox,
}

impl State {
    pub fn new(
        registry: &Registry,
        failsafe: FailsafeLimits,
        limits: DriveLimits,
        host: HostConfig,
    ) -> State {
        let robots = registry
            .entries()
            .iter()
            .map(|&entry| RobotState {
                entry,
                addr: None,
                attached: false,
                link: LinkHealth::default(),
                pose: None,
                condition: Condition::Unregistered,
                tracked_once: false,
                lost_since: None,
                next_probe_at: None,
                next_limits_at: None,
                last_stop_at: None,
                commanded: [0.0; 2],
            })
            .collect();
        State {
            start: Instant::now(),
            failsafe,
            limits,
            host,
            robots,
            by_addr: HashMap::new(),
            unknown_macs: BTreeSet::new(),
            events: EventLog::default(),
            counters: BridgeCounters::default(),
            pose_counters: SourceCounters::default(),
            rtt: Histogram::default(),
            reply_read_delay: Histogram::default(),
            armed: false,
            last_command_at: None,
            probes_after_commands_at: None,
            last_step: None,
            stalled_since: None,
            outbox: Outbox::default(),
        }
    }

    pub fn since_start_s(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.start).as_secs_f64()
    }

    fn event(&mut self, now: Instant, robot: Option<u32>, kind: EventKind) {
        let at_s = self.since_start_s(now);
        self.events.push(at_s, robot, kind);
    }

    /// A datagram from `from` arrived at `now`.
    pub fn handle_datagram(&mut self, bytes: &[u8], from: SocketAddr, now: Instant) {
        self.counters.datagrams += 1;
        let Ok(report) = Report::parse(bytes) else {
            self.counters.malformed += 1;
            return;
        };
        if let Report::Registration { mac } = report {
            self.register(mac, from, now);
            return;
        }
        let Some(&i) = self.by_addr.get(&from) else {
            self.counters.unknown_sender += 1;
            return;
        };
        let id = self.robots[i].entry.id;
        let link = &mut self.robots[i].link;
        match report {
            Report::Heartbeat(h) => link.heartbeat(now, h),
            Report::BattVolt { v_bat_volts, .. } => {
                if let Some(rtt_s) = link.probe_answered(now, v_bat_volts) {
                    self.rtt.record(rtt_s);
                }
            }
            Report::Status(t) => {
                let (msg, parameters) = texts(&t);
                link.status(now, &msg);
                self.event(now, Some(id), EventKind::Status { msg, parameters });
            }
            Report::Error(t) => {
                let (msg, parameters) = texts(&t);
                link.heard(now);
                link.errors += 1;
                self.event(now, Some(id), EventKind::RobotError { msg, parameters });
            }
            Report::BattEmpty { .. } | Report::Radio(_) | Report::Registration { .. } => {
                link.heard(now)
            }
        }
    }

    fn register(&mut self, mac: MacAddress, from: SocketAddr, now: Instant) {
        let Some(i) = self.robots.iter().position(|r| r.entry.mac == mac) else {
            self.counters.unknown_mac += 1;
            if self.unknown_macs.insert(mac) {
                let mac = mac.to_string();
                self.event(now, None, EventKind::UnknownRobot { mac });
            }
            return;
        };
        let r = &mut self.robots[i];
        if let Some(old) = r.addr.replace(from)
            && old != from
        {
            self.by_addr.remove(&old);
        }
        self.by_addr.insert(from, i);
        let mut host = self.host.clone();
        if let Some(p) = r.entry.send_to_port {
            host.send_to_port = p;
        }
        host.network.receive_on_port = r.entry.receive_on_port;
        r.link.registered(now);
        self.send_to(i, &Command::HostIp(host));
        let phase = self.probe_phase(i);
        let r = &mut self.robots[i];
        r.next_limits_at = Some(now);
        r.next_probe_at = Some(now + phase);
        let (id, registration) = (r.entry.id, r.link.registrations);
        self.send_limits(i, now);
        let kind = EventKind::Registered {
            mac: mac.to_string(),
            addr: from.to_string(),
            registration,
        };
        self.event(now, Some(id), kind);
    }

    /// Queues `command` for robot `i` (if registered), counting it (one that then
    /// does not encode or that the OS refuses is counted in `send_failures`).
    pub fn send_to(&mut self, i: usize, command: &Command) {
        let r = &mut self.robots[i];
        if let Some(addr) = r.addr {
            r.link.datagrams_sent += 1;
            self.outbox.push(addr, command);
        }
    }

    fn send_limits(&mut self, i: usize, now: Instant) {
        let l = self.limits;
        let v = Command::SetVelocitiesMax {
            v_max_mps: l.v_max_mps as f32,
            w_max_degps: l.w_max_degps as f32,
        };
        self.send_to(i, &v);
        let rps = Command::SetRpsMax {
            rps_max: l.rps_max as f32,
        };
        self.send_to(i, &rps);
        self.robots[i].next_limits_at = Some(now + Duration::from_secs_f64(LIMITS_REPEAT_S));
    }

    /// Takes in observations from the pose source.
    pub fn offer_poses(&mut self, observations: &[PoseObservation]) {
        for obs in observations {
            let found = self.robots.iter_mut().find(|r| match obs.key {
                PoseKey::Id(id) => r.entry.id == id,
                PoseKey::Mac(mac) => r.entry.mac == mac,
            });
            match found {
                Some(r) => {
                    if !LatestPose::offer(&mut r.pose, obs) {
                        self.counters.stale_poses += 1;
                    }
                }
                None => self.counters.unknown_poses += 1,
            }
        }
    }

    /// Robot `i`'s condition at `now`.
    pub fn condition_of(&self, i: usize, now: Instant) -> Condition {
        let r = &self.robots[i];
        let f = &self.failsafe;
        if r.addr.is_none() {
            Condition::Unregistered
        } else if r
            .link
            .silent_for_s(now)
            .is_none_or(|s| s > f.link_timeout_s)
        {
            Condition::LinkDown
        } else {
            match &r.pose {
                None => Condition::NeverSeen,
                Some(p) if p.age_s(now) > f.pose_stale_s => Condition::Stale,
                Some(_) => Condition::Tracked,
            }
        }
    }

    /// Updates every robot's condition (logging losses and recoveries), detects a
    /// stalled twin, and while a run is on stops whoever must be stopped.
    pub fn evaluate(&mut self, now: Instant) {
        for i in 0..self.robots.len() {
            let c = self.condition_of(i, now);
            let r = &mut self.robots[i];
            if c == r.condition {
                continue;
            }
            let id = r.entry.id;
            r.condition = c;
            let kind = if c.is_tracked() {
                let after = r.lost_since.take().map(|t| (now - t).as_secs_f64());
                r.tracked_once = true;
                after.map(|after_s| EventKind::Recovered { after_s })
            } else {
                r.lost_since.get_or_insert(now);
                r.tracked_once.then_some(EventKind::Lost { condition: c })
            };
            if let Some(kind) = kind {
                self.event(now, Some(id), kind);
            }
        }
        if !self.armed {
            return;
        }
        if let Some(last) = self.last_command_at {
            let silent_s = (now - last).as_secs_f64();
            if silent_s > self.failsafe.twin_stall_s && self.stalled_since.is_none() {
                self.stalled_since = Some(now);
                self.event(now, None, EventKind::TwinStalled { silent_s });
            }
        }
        let stalled = self.stalled_since.is_some();
        let repeat = Duration::from_secs_f64(STOP_REPEAT_S);
        for i in 0..self.robots.len() {
            let r = &self.robots[i];
            let due = r.last_stop_at.is_none_or(|t| now >= t + repeat);
            if r.attached && due && (stalled || !r.condition.is_tracked()) {
                self.stop_robot(i, now);
            }
        }
    }

    /// Queues step `step`'s commands `[v_mps, omega_radps]` for the robots
    /// `attached` (indices, in order; a missing command is a stop), and nothing
    /// else: the probes that are due follow [`PROBES_AFTER_COMMANDS`] later
    /// ([`send_probes_after_commands`](Self::send_probes_after_commands)). A step not
    /// newer than the last is dropped and counted; a robot that is not tracked, or a
    /// non-finite command, gets a stop instead. Ends a twin stall.
    pub fn command_step(
        &mut self,
        step: u64,
        attached: &[usize],
        commands: &[[f64; 2]],
        now: Instant,
    ) {
        if self.last_step.is_some_and(|last| step <= last) {
            self.counters.stale_commands += 1;
            return;
        }
        self.last_step = Some(step);
        if self.stalled_since.take().is_some() {
            let stalled_for_s = self
                .last_command_at
                .map_or(0.0, |t| (now - t).as_secs_f64());
            self.event(now, None, EventKind::TwinResumed { stalled_for_s });
        }
        self.last_command_at = Some(now);
        self.armed = true;
        for (j, &i) in attached.iter().enumerate() {
            if self.robots[i].addr.is_none() {
                continue;
            }
            let u = commands.get(j).copied().unwrap_or([0.0; 2]);
            if u.iter().all(|x| x.is_finite()) && self.condition_of(i, now).is_tracked() {
                let r = &mut self.robots[i];
                r.commanded = u;
                r.link.commands_sent += 1;
                let cmd = Command::SetVelocities {
                    v_mps: u[0] as f32,
                    w_radps: u[1] as f32,
                };
                self.send_to(i, &cmd);
            } else {
                self.stop_robot(i, now);
            }
        }
        self.probes_after_commands_at = Some(now + PROBES_AFTER_COMMANDS);
    }

    /// Sends the probes of the commanded robots that are due by
    /// [`probes_after_commands_at`](Self::probes_after_commands_at) (the I/O thread
    /// calls it then), each timed from `now`. Probes at the command rate thus follow
    /// every step, slower ones every few steps, always clear of the commands.
    pub fn send_probes_after_commands(&mut self, now: Instant) {
        let Some(window) = self.probes_after_commands_at.take() else {
            return;
        };
        for i in 0..self.robots.len() {
            let r = &self.robots[i];
            if r.attached && r.addr.is_some() && r.next_probe_at.is_some_and(|t| t <= window) {
                self.probe(i, now, window, 0.0);
            }
        }
    }

    pub fn stop_robot(&mut self, i: usize, now: Instant) {
        let r = &mut self.robots[i];
        r.last_stop_at = Some(now);
        r.commanded = [0.0; 2];
        if r.addr.is_some() {
            r.link.stops_sent += 1;
            self.send_to(i, &Command::StopAllRobots);
        }
    }

    /// Sends probes and repeated limits that are due. `slack` delays probes (while
    /// the twin commands, the commanded robots' probes follow its steps).
    pub fn maintain(&mut self, now: Instant, slack: Duration) {
        for i in 0..self.robots.len() {
            if self.robots[i].next_limits_at.is_some_and(|t| now >= t) {
                self.send_limits(i, now);
            }
            if self.robots[i]
                .next_probe_at
                .is_some_and(|t| now >= t + slack)
            {
                self.probe(i, now, now, IO_PROBE_FLOOR_S);
            }
        }
    }

    /// Robot `i`'s share of a probe period: the robots' probes are spread over the
    /// period by registry index, so that at probes slower than the steps each step
    /// probes only its share of the robots (a third at 10 Hz and 30 Hz steps), not
    /// all of them in one burst every few steps.
    fn probe_phase(&self, i: usize) -> Duration {
        let hz = self.failsafe.probe_hz;
        if hz <= 0.0 || self.robots.is_empty() {
            return Duration::ZERO;
        }
        Duration::from_secs_f64(i as f64 / self.robots.len() as f64 / hz)
    }

    /// Sends robot `i` a probe at `now`; the next is due a probe period after
    /// `scheduled` (when this one was due to go: the cadence does not drift with
    /// the I/O thread's wake-ups), but not sooner than `floor_s`.
    pub fn probe(&mut self, i: usize, now: Instant, scheduled: Instant, floor_s: f64) {
        let hz = self.failsafe.probe_hz;
        let r = &mut self.robots[i];
        if r.addr.is_none() {
            return;
        }
        if hz <= 0.0 {
            r.next_probe_at = None;
            return;
        }
        // Up to 3 ms early still counts as due, so probes at the command rate
        // follow every command despite jitter.
        let period = (1.0 / hz - 0.003).max(floor_s);
        r.next_probe_at = Some(scheduled + Duration::from_secs_f64(period));
        r.link.probe_sent(now);
        self.send_to(i, &Command::GetBattVolt);
    }
}

fn texts(t: &firmware::protocol::Text) -> (String, Option<String>) {
    let parameters = t.parameters.as_ref().map(|p| p.as_str().to_string());
    (t.msg.as_str().to_string(), parameters)
}

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;
