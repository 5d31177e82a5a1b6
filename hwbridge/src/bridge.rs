//! [`Bridge`]: the robots' UDP server, the registry, link health, the pose source
//! and the failsafes, behind three calls a control loop makes each step:
//! [`observe`](Bridge::observe) (blocks until the step is due in real time, then
//! reports every attached robot), [`command`](Bridge::command) (sends the step's
//! commands) and, at the end, [`finish`](Bridge::finish).

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use firmware::Command;
use firmware::hal::Network;
use firmware::protocol::HostConfig;
use serde::Serialize;

use crate::config::{BridgeConfig, PoseSettings};
use crate::events::{Condition, Event, EventKind};
use crate::io::{self, Shared};
use crate::pose::{PoseSource, TrackerFeed};
use crate::report::{BridgeHandle, BridgeReport};
use crate::state::State;

/// Why the bridge cannot start or go on.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A socket could not be bound.
    #[error("cannot bind the {what} socket on {addr}: {source}")]
    Bind {
        /// Which socket.
        what: &'static str,
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The I/O thread could not be started.
    #[error("cannot start the bridge's I/O thread: {0}")]
    Thread(std::io::Error),
    /// A robot the caller wants is not in the registry.
    #[error("robot {0} is physical in the scene but not in the bridge's registry")]
    UnknownRobot(u32),
    /// The `channel` pose source needs [`Bridge::start_with_source`].
    #[error("pose source `channel`: start the bridge with its source (Bridge::start_with_source)")]
    NoSource,
    /// Not every robot registered and was seen in time.
    #[error("after {waited_s:.1} s, not ready: {}", describe(.waiting))]
    NotReady {
        /// How long it waited (s).
        waited_s: f64,
        /// The robots not yet tracked, with why.
        waiting: Vec<(u32, Condition)>,
    },
    /// The in-process emulator could not start.
    #[error("emulator: {0}")]
    Emulator(#[from] gritsbot_emu::EmuError),
    /// The emulator's derived registry is invalid.
    #[error(transparent)]
    Registry(#[from] crate::registry::RegistryError),
}

fn describe(waiting: &[(u32, Condition)]) -> String {
    let parts: Vec<String> = waiting
        .iter()
        .map(|(id, c)| {
            format!(
                "robot {id} {}",
                serde_json::to_string(c)
                    .unwrap_or_default()
                    .trim_matches('"')
            )
        })
        .collect();
    parts.join(", ")
}

/// One attached robot at one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Observed {
    /// Its scene id.
    pub id: u32,
    /// Whether it can be followed, or why not.
    pub condition: Condition,
    /// Its newest pose `[x_m, y_m, theta_rad]`, if any (also when stale).
    pub pose: Option<[f64; 3]>,
    /// Seconds since that pose arrived.
    pub age_s: Option<f64>,
}

/// A robot's battery as its reports give it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotPower {
    /// Battery voltage (V, `vBat`).
    pub v_bat_volts: f64,
    /// Battery current (A, `iBat`; positive discharging).
    pub i_bat_amps: f64,
    /// What its charger does.
    pub charger: firmware::hal::ChargerStatus,
}

/// The bridge. Dropping it stops every robot and the I/O thread.
pub struct Bridge {
    shared: Arc<Shared>,
    socket: UdpSocket,
    thread: Option<JoinHandle<()>>,
    attached: Vec<usize>,
    pace: bool,
    pace_origin: Option<Instant>,
    pace_last_s: f64,
    ready_timeout: Duration,
    local_addr: SocketAddr,
    pose_addr: Option<SocketAddr>,
    pub(crate) emulator: Option<Arc<gritsbot_emu::Emulator>>,
    /// The caller's thread, raised to real-time priority (put back on drop).
    raised: Option<crate::priority::Raised>,
}

impl Bridge {
    /// Binds the robot socket and the configured pose source and starts the I/O
    /// thread. Every registry robot is attached, in id order.
    pub fn start(config: &BridgeConfig) -> Result<Bridge, BridgeError> {
        let PoseSettings::Tracker { listen } = &config.pose else {
            return Err(BridgeError::NoSource);
        };
        let bind_err = |source| BridgeError::Bind {
            what: "pose feed",
            addr: *listen,
            source,
        };
        let feed = TrackerFeed::bind(*listen).map_err(bind_err)?;
        let pose_addr = feed.local_addr().map_err(bind_err)?;
        let mut bridge = Bridge::start_with_source(config, Some(Box::new(feed)))?;
        bridge.pose_addr = Some(pose_addr);
        Ok(bridge)
    }

    /// As [`start`](Self::start), with the given pose source instead of the
    /// configured one (`None`: no poses; every robot stays `NeverSeen`).
    pub fn start_with_source(
        config: &BridgeConfig,
        source: Option<Box<dyn PoseSource>>,
    ) -> Result<Bridge, BridgeError> {
        let bind_err = |source| BridgeError::Bind {
            what: "robot",
            addr: config.listen,
            source,
        };
        let socket = crate::net::bind_udp(config.listen).map_err(bind_err)?;
        let local_addr = socket.local_addr().map_err(bind_err)?;
        let thread_socket = socket.try_clone().map_err(bind_err)?;
        let n = &config.network;
        let host = HostConfig {
            host: config.host_ip(local_addr),
            send_to_port: local_addr.port(),
            network: Network {
                ssid: heapless::String::try_from(n.ssid.as_str()).unwrap_or_default(),
                passphrase: heapless::String::try_from(n.passphrase.as_str()).unwrap_or_default(),
                channel: n.channel,
                receive_on_port: firmware::robot::DEFAULT_LISTEN_PORT,
            },
        };
        let mut state = State::new(&config.registry, config.failsafe, config.limits, host);
        for r in &mut state.robots {
            r.attached = true;
        }
        let realtime = config.realtime_priority;
        let raised = realtime.and_then(|priority| {
            let raised = crate::priority::Raised::current_thread(priority);
            state.events.push(
                0.0,
                None,
                EventKind::Realtime {
                    thread: "caller".into(),
                    priority,
                    refused: raised.as_ref().err().cloned(),
                },
            );
            raised.ok()
        });
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            state: std::sync::Mutex::new(state),
        });
        let thread_shared = Arc::clone(&shared);
        // The I/O thread says when it has asked for its priority (the events hold
        // both answers when `start` returns).
        let (asked, asked_rx) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("hwbridge-io".into())
            .spawn(move || {
                if let Some(priority) = realtime {
                    let refused = crate::priority::raise_current_thread(priority).err();
                    let mut state = thread_shared.lock();
                    let at_s = state.since_start_s(Instant::now());
                    state.events.push(
                        at_s,
                        None,
                        EventKind::Realtime {
                            thread: "io".into(),
                            priority,
                            refused,
                        },
                    );
                }
                drop(asked);
                io::run(&thread_shared, &thread_socket, source)
            })
            .map_err(BridgeError::Thread)?;
        // Returns when the thread dropped its end (or ended).
        let _ = asked_rx.recv();
        Ok(Bridge {
            shared,
            socket,
            thread: Some(thread),
            attached: (0..config.registry.len()).collect(),
            pace: config.pace,
            pace_origin: None,
            pace_last_s: 0.0,
            ready_timeout: Duration::from_secs_f64(config.failsafe.ready_timeout_s),
            local_addr,
            pose_addr: None,
            emulator: None,
            raised,
        })
    }

    /// Where robots register and send (the emulator's `server`).
    #[must_use]
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Where the tracker feed is received, if it is one.
    #[must_use]
    pub fn pose_addr(&self) -> Option<SocketAddr> {
        self.pose_addr
    }

    /// The in-process emulator of a dry run.
    #[must_use]
    pub fn emulator(&self) -> Option<&gritsbot_emu::Emulator> {
        self.emulator.as_deref()
    }

    /// The robots the run drives, in the order `observe` and `command` use (the
    /// scene order of its physical robots). Others are registered and watched but
    /// never commanded.
    pub fn attach(&mut self, ids: &[u32]) -> Result<(), BridgeError> {
        let mut state = self.shared.lock();
        let mut attached = Vec::with_capacity(ids.len());
        for &id in ids {
            let i = state
                .robots
                .iter()
                .position(|r| r.entry.id == id)
                .ok_or(BridgeError::UnknownRobot(id))?;
            attached.push(i);
        }
        for (i, r) in state.robots.iter_mut().enumerate() {
            r.attached = attached.contains(&i);
        }
        self.attached = attached;
        Ok(())
    }

    /// The attached robots' ids, in order.
    #[must_use]
    pub fn attached_ids(&self) -> Vec<u32> {
        let state = self.shared.lock();
        self.attached
            .iter()
            .map(|&i| state.robots[i].entry.id)
            .collect()
    }

    /// Every attached robot's battery as it last reported it, in order: its
    /// newest heartbeat's `vBat` and `iBat` and its charger state (see
    /// [`LinkHealth::charger`](crate::LinkHealth)); `None` before its first
    /// heartbeat.
    #[must_use]
    pub fn power(&self) -> Vec<Option<RobotPower>> {
        let state = self.shared.lock();
        self.attached
            .iter()
            .map(|&i| {
                let link = &state.robots[i].link;
                let h = link.last_heartbeat?;
                Some(RobotPower {
                    v_bat_volts: f64::from(h.v_bat_volts),
                    i_bat_amps: f64::from(h.i_bat_amps),
                    charger: link.charger.unwrap_or_default(),
                })
            })
            .collect()
    }

    /// Waits until every attached robot is tracked (registered, heard, a fresh
    /// pose); `None` waits `failsafe.ready_timeout_s`.
    pub fn wait_ready(&self, timeout: Option<Duration>) -> Result<(), BridgeError> {
        let started = Instant::now();
        let timeout = timeout.unwrap_or(self.ready_timeout);
        loop {
            let waiting = self.waiting();
            if waiting.is_empty() {
                return Ok(());
            }
            if started.elapsed() >= timeout {
                let waited_s = started.elapsed().as_secs_f64();
                return Err(BridgeError::NotReady { waited_s, waiting });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn waiting(&self) -> Vec<(u32, Condition)> {
        let state = self.shared.lock();
        let now = Instant::now();
        self.attached
            .iter()
            .map(|&i| (state.robots[i].entry.id, state.condition_of(i, now)))
            .filter(|(_, c)| !c.is_tracked())
            .collect()
    }

    /// Blocks until twin time `time_s` is due in real time (when `pace` is on), then
    /// reports every attached robot. The first call sets the origin. A step that
    /// comes later than one step period (a slow or stalled twin) does not wait and
    /// moves the origin, so the twin never runs faster than real time to catch up:
    /// physical robots cannot.
    pub fn observe(&mut self, time_s: f64) -> Vec<Observed> {
        if self.pace {
            let at = Duration::from_secs_f64(time_s.max(0.0));
            let period = Duration::from_secs_f64((time_s - self.pace_last_s).clamp(0.0, 1.0));
            self.pace_last_s = time_s;
            let now = Instant::now();
            let origin = *self.pace_origin.get_or_insert_with(|| now - at);
            let due = origin + at;
            match due.checked_duration_since(now) {
                Some(wait) => std::thread::sleep(wait),
                None if now - due > period => self.pace_origin = Some(now - at),
                None => {}
            }
        }
        let now = Instant::now();
        self.shared.update(&self.socket, |state| {
            state.evaluate(now);
            self.attached
                .iter()
                .map(|&i| {
                    let r = &state.robots[i];
                    Observed {
                        id: r.entry.id,
                        condition: r.condition,
                        pose: r.pose.map(|p| p.pose),
                        age_s: r.pose.map(|p| p.age_s(now)),
                    }
                })
                .collect()
        })
    }

    /// Sends step `step`'s commands `[v_mps, omega_radps]`, one per attached robot
    /// in order (missing ones: stop). Only the newest step counts: a step not newer
    /// than one already sent is dropped and counted. A robot that is not tracked, or
    /// a non-finite command, gets a stop instead. The batch is decided under the
    /// state's lock and sent after it is released (on Linux 16 datagrams per
    /// `sendmmsg` call). It holds commands only: the probes that are due follow from
    /// the I/O thread [`PROBES_AFTER_COMMANDS`](crate::PROBES_AFTER_COMMANDS)
    /// later, once the robots have taken their commands, so no command waits behind
    /// a probe or its reply.
    pub fn command(&mut self, step: u64, commands: &[[f64; 2]]) {
        let attached = &self.attached;
        self.shared.update(&self.socket, |state| {
            state.command_step(step, attached, commands, Instant::now());
        });
    }

    /// Sends step `step`'s commands by robot id (for a replay from another process);
    /// attached robots not named get a stop.
    pub fn command_ids(&mut self, step: u64, commands: &[(u32, [f64; 2])]) {
        let ids = self.attached_ids();
        let ordered: Vec<[f64; 2]> = ids
            .iter()
            .map(|id| {
                commands
                    .iter()
                    .find(|(c, _)| c == id)
                    .map_or([0.0; 2], |(_, u)| *u)
            })
            .collect();
        self.command(step, &ordered);
    }

    /// Sends robot `id` any command (LEDs, a pose, deep sleep); false if it is not
    /// registered. Velocity commands belong in [`command`](Self::command).
    pub fn send(&self, id: u32, command: &Command) -> bool {
        self.shared.update(&self.socket, |state| {
            let Some(i) = state
                .robots
                .iter()
                .position(|r| r.entry.id == id && r.addr.is_some())
            else {
                return false;
            };
            state.send_to(i, command);
            true
        })
    }

    /// Forgets the round trips and read delays measured so far (a benchmark's
    /// warm-up).
    pub fn reset_rtt(&self) {
        let mut state = self.shared.lock();
        state.rtt = crate::latency::Histogram::default();
        state.reply_read_delay = crate::latency::Histogram::default();
    }

    /// Stops every registered robot now (three stops, in case one is lost).
    pub fn stop_all(&self) {
        self.shared.update(&self.socket, |state| {
            let now = Instant::now();
            for _ in 0..3 {
                for i in 0..state.robots.len() {
                    state.stop_robot(i, now);
                }
            }
        });
    }

    /// The run ends: every robot stops, the failsafes disarm, step numbers may
    /// start over.
    pub fn finish(&mut self) {
        self.stop_all();
        let mut state = self.shared.lock();
        let at_s = state.since_start_s(Instant::now());
        state.events.push(at_s, None, EventKind::Finished);
        state.armed = false;
        state.last_step = None;
        state.last_command_at = None;
        state.stalled_since = None;
        self.pace_origin = None;
    }

    /// A cloneable view of the bridge's reports and events, for after the bridge
    /// went into a `Twin`.
    #[must_use]
    pub fn handle(&self) -> BridgeHandle {
        BridgeHandle {
            shared: Arc::clone(&self.shared),
            emulator: self.emulator.clone(),
        }
    }

    /// Every event so far, in order.
    #[must_use]
    pub fn events(&self) -> Vec<Event> {
        self.handle().events()
    }

    /// Everything the bridge knows now.
    #[must_use]
    pub fn report(&self) -> BridgeReport {
        self.handle().report()
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        self.stop_all();
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(r) = self.raised.take() {
            r.restore();
        }
    }
}
