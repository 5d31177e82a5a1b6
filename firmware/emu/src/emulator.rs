//! The emulator in real time: threads that step the [`Fleet`] at `tick_hz` against
//! the wall clock, publish ground truth over UDP at `truth_rate_hz`, and keep the
//! latest truth and counters for in-process readers. Between ticks each waits on its
//! robots' sockets at once: a datagram wakes its robot, which reacts at once
//! ([`Fleet::serve`]) as the real firmware's loop would, instead of at its next tick.
//!
//! The robots are split into consecutive shares, one per thread
//! ([`EmulatorConfig::threads_used`]): a step's command batch reaches every robot
//! within about a millisecond, and one thread answering 100 robots one after the
//! other (about 15 us of system calls and firmware each) would be the batch's tail.
//! The threads share one clock origin, so they tick together; each sends its robots'
//! ground truth as a partial frame (a valid map of its robots, with its time).

use std::net::{SocketAddr, SocketAddrV4, UdpSocket};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use firmware::Counters;
use firmware::time::{Duration, Instant};

use crate::config::EmulatorConfig;
use crate::fleet::{EmuError, Fleet, RobotInfo};
use crate::truth::TruthFrame;

/// Most robots per ground-truth datagram; larger fleets send several datagrams per
/// frame, each a valid partial map with the same `t`.
pub const TRUTH_ROBOTS_PER_DATAGRAM: usize = 200;
/// Behind the wall clock by more than this many steps, the emulator stops catching up
/// step by step and integrates the remaining time in one step.
const MAX_CATCH_UP_STEPS: u64 = 200;

#[derive(Default)]
struct Snapshot {
    truth: TruthFrame,
    counters: Vec<Counters>,
    /// When each robot's drive last changed (emulator time).
    drive_changes: Vec<Option<firmware::time::Instant>>,
    truth_frames_sent: u64,
    long_steps: u64,
}

/// One thread's share of the robots and what the thread publishes.
struct Shard {
    /// Its robots' ids.
    ids: Range<usize>,
    snapshot: Mutex<Snapshot>,
    /// Set when one of its robots' `frozen` changed.
    faults_changed: AtomicBool,
}

struct Shared {
    stop: AtomicBool,
    /// In robot order.
    shards: Vec<Shard>,
    /// Injected freezes, by robot id: the robot's thread applies them before its
    /// next step.
    frozen: Vec<AtomicBool>,
}

impl Shared {
    fn shard_of(&self, id: usize) -> Option<&Shard> {
        self.shards.iter().find(|s| s.ids.contains(&id))
    }
}

/// A running emulator. Dropping it stops the threads.
pub struct Emulator {
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
    robots: Vec<RobotInfo>,
    truth_from: Option<SocketAddr>,
    /// The emulator time's origin: the firmware's `Instant::ZERO`.
    start: std::time::Instant,
}

impl Emulator {
    /// Validates the config, binds every socket (errors come back here, not from the
    /// threads), boots the robots and starts stepping them in real time.
    pub fn spawn(config: EmulatorConfig) -> Result<Emulator, EmuError> {
        let truth = match config.truth_to {
            Some(to) => {
                let socket = UdpSocket::bind(SocketAddrV4::new(config.bind_ip, 0))
                    .map_err(EmuError::Truth)?;
                Some((socket, to))
            }
            None => None,
        };
        let threads = config.threads_used();
        let fleet = Fleet::new(config)?;
        let robots = fleet.robots();
        let truth_from = truth.as_ref().and_then(|(s, _)| s.local_addr().ok());
        let parts = fleet.split(threads);
        let mut first = 0;
        let shards = parts
            .iter()
            .map(|part| {
                let ids = first..first + part.robots().len();
                first = ids.end;
                Shard {
                    ids,
                    snapshot: Mutex::new(Snapshot {
                        truth: part.truth(),
                        counters: part.counters(),
                        drive_changes: part.drive_changes(),
                        ..Snapshot::default()
                    }),
                    faults_changed: AtomicBool::new(false),
                }
            })
            .collect();
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            shards,
            frozen: (0..robots.len()).map(|_| AtomicBool::new(false)).collect(),
        });
        // One origin for every thread: they tick on the same grid.
        let start = std::time::Instant::now();
        let mut emulator = Emulator {
            shared,
            threads: Vec::with_capacity(parts.len()),
            robots,
            truth_from,
            start,
        };
        for (shard, part) in parts.into_iter().enumerate() {
            let truth = match &truth {
                Some((socket, to)) => Some((socket.try_clone().map_err(EmuError::Truth)?, *to)),
                None => None,
            };
            let thread_shared = Arc::clone(&emulator.shared);
            // Dropping `emulator` on an error stops the threads already started.
            let thread = std::thread::Builder::new()
                .name("gritsbot-emu".into())
                .spawn(move || run(part, truth, &thread_shared, shard, start))
                .map_err(EmuError::Thread)?;
            emulator.threads.push(thread);
        }
        Ok(emulator)
    }

    /// Every robot's id, MAC and socket address, by id.
    pub fn robots(&self) -> &[RobotInfo] {
        &self.robots
    }

    /// How many threads run the robots.
    pub fn threads(&self) -> usize {
        self.shared.shards.len()
    }

    /// Where the ground-truth datagrams come from, if a stream was configured.
    pub fn truth_source(&self) -> Option<SocketAddr> {
        self.truth_from
    }

    /// The latest ground truth (updated every simulation step), every robot by id;
    /// its time is the earliest of the threads' (they are at most a step apart).
    pub fn truth(&self) -> TruthFrame {
        let mut frame = TruthFrame {
            t_secs: f64::INFINITY,
            robots: Vec::with_capacity(self.robots.len()),
        };
        for shard in &self.shared.shards {
            let snap = lock(shard);
            frame.t_secs = frame.t_secs.min(snap.truth.t_secs);
            frame.robots.extend_from_slice(&snap.truth.robots);
        }
        frame
    }

    /// Every robot's firmware counters, by id (updated every step).
    pub fn counters(&self) -> Vec<Counters> {
        let mut counters = Vec::with_capacity(self.robots.len());
        for shard in &self.shared.shards {
            counters.extend_from_slice(&lock(shard).counters);
        }
        counters
    }

    /// When each robot's drive (a velocity, wheel speeds, a target pose, stopped)
    /// last changed, by id, on this host's clock (updated every step, to the
    /// microsecond): the moment a new command took effect, which a command's
    /// one-way latency is measured to.
    pub fn drive_change_times(&self) -> Vec<Option<std::time::Instant>> {
        let mut times = Vec::with_capacity(self.robots.len());
        for shard in &self.shared.shards {
            times.extend(
                lock(shard).drive_changes.iter().map(|t| {
                    t.map(|t| self.start + std::time::Duration::from_micros(t.as_micros()))
                }),
            );
        }
        times
    }

    /// Ground-truth frames sent over UDP so far (each thread sends its robots'
    /// part of every frame; this counts the first thread's).
    pub fn truth_frames_sent(&self) -> u64 {
        self.shared
            .shards
            .first()
            .map_or(0, |s| lock(s).truth_frames_sent)
    }

    /// Times a thread fell so far behind the wall clock that it integrated the
    /// backlog in one long step (a sign the machine is overloaded), all threads.
    pub fn long_steps(&self) -> u64 {
        self.shared.shards.iter().map(|s| lock(s).long_steps).sum()
    }

    /// Freezes robot `id`'s software, as the testbed's robots sometimes froze:
    /// it stops answering (no heartbeats, no replies) and stops driving (its
    /// steppers get no pulses). `false` has an operator power-cycle it: it
    /// reboots and registers again. Takes effect at the robots' next step.
    /// Returns false for an unknown `id`.
    pub fn set_frozen(&self, id: usize, frozen: bool) -> bool {
        let (Some(f), Some(shard)) = (self.shared.frozen.get(id), self.shared.shard_of(id)) else {
            return false;
        };
        f.store(frozen, Ordering::Relaxed);
        shard.faults_changed.store(true, Ordering::Release);
        true
    }

    /// Stops the robots' threads and waits for them.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn lock(shard: &Shard) -> MutexGuard<'_, Snapshot> {
    // The threads never panic while holding the lock; if one did, the data is
    // still a consistent snapshot.
    shard
        .snapshot
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop();
    }
}

fn send_truth(frame: &TruthFrame, socket: &UdpSocket, to: SocketAddr) {
    for chunk in frame.robots.chunks(TRUTH_ROBOTS_PER_DATAGRAM) {
        let part = TruthFrame {
            t_secs: frame.t_secs,
            robots: chunk.to_vec(),
        };
        // Nobody listening is fine: ground truth is fire-and-forget like a tracker's.
        let _ = socket.send_to(part.to_json().as_bytes(), to);
    }
}

/// Polls one woken robot gets in a row while its radio still holds datagrams; the
/// rest wait for its next tick (a flood cannot starve the others).
const MAX_POLLS_PER_WAKE: usize = 8;

/// One thread's real-time loop state: its part of the fleet, the tick clock and the
/// truth stream.
struct Runner<'a> {
    fleet: Fleet,
    truth: Option<(UdpSocket, SocketAddr)>,
    shared: &'a Shared,
    shard: &'a Shard,
    start: std::time::Instant,
    tick_micros: u64,
    steps: u64,
    next_truth_secs: f64,
}

fn run(
    fleet: Fleet,
    truth: Option<(UdpSocket, SocketAddr)>,
    shared: &Shared,
    shard: usize,
    start: std::time::Instant,
) {
    let tick_micros = (1e6 / fleet.config().tick_hz).round().max(1.0) as u64;
    let mut runner = Runner {
        fleet,
        truth,
        shared,
        shard: &shared.shards[shard],
        start,
        tick_micros,
        steps: 0,
        next_truth_secs: 0.0,
    };
    // Wait on every robot's socket: a datagram wakes its robot at once, as the real
    // firmware's loop would take it in, instead of at the robot's next tick. Without
    // a poller (it does not fail on Linux, but be safe), robots poll at ticks only.
    let mut poll = mio::Poll::new().ok().filter(|p| {
        runner
            .fleet
            .radios_mut()
            .enumerate()
            .try_for_each(|(id, radio)| radio.register(p.registry(), mio::Token(id)))
            .is_ok()
    });
    let mut events = mio::Events::with_capacity(256);
    while !shared.stop.load(Ordering::Relaxed) {
        let due = runner.start.elapsed().as_micros() as u64 / tick_micros;
        if due > runner.steps {
            runner.tick(due);
        }
        let next = std::time::Duration::from_micros((runner.steps + 1) * tick_micros);
        let Some(wait) = next.checked_sub(runner.start.elapsed()) else {
            continue;
        };
        match poll.as_mut() {
            // Interrupted or failed: the loop comes round again.
            Some(p) => {
                if p.poll(&mut events, Some(wait)).is_ok() {
                    for event in &events {
                        runner.serve(event.token().0);
                    }
                }
            }
            None => std::thread::sleep(wait),
        }
    }
}

impl Runner<'_> {
    /// The emulator's time now, as the firmware counts it.
    fn now(&self) -> Instant {
        Instant::from_micros(self.start.elapsed().as_micros() as u64)
    }

    /// A datagram reached robot `id`: it reacts now, as often as its radio holds more.
    fn serve(&mut self, id: usize) {
        for _ in 0..MAX_POLLS_PER_WAKE {
            let now = self.now();
            if !self.fleet.serve(id, now) {
                break;
            }
        }
    }

    /// Applies freezes set through [`Emulator::set_frozen`] to this thread's robots.
    fn apply_faults(&mut self) {
        if self.shard.faults_changed.swap(false, Ordering::Acquire) {
            let ids = self.shard.ids.clone();
            for (i, f) in self.shared.frozen[ids].iter().enumerate() {
                let frozen = f.load(Ordering::Relaxed);
                if self.fleet.is_frozen(i) != frozen {
                    self.fleet.set_frozen(i, frozen);
                }
            }
        }
    }

    /// Steps the fleet up to step `due`, then publishes the truth and counters.
    fn tick(&mut self, due: u64) {
        self.apply_faults();
        let dt = Duration::from_micros(self.tick_micros);
        let mut long_step = false;
        if due > self.steps + MAX_CATCH_UP_STEPS {
            self.fleet
                .step(Duration::from_micros((due - self.steps) * self.tick_micros));
            self.steps = due;
            long_step = true;
        }
        while self.steps < due {
            self.fleet.step(dt);
            self.steps += 1;
        }
        let frame = self.fleet.truth();
        let mut sent = false;
        if let Some((socket, to)) = &self.truth
            && frame.t_secs >= self.next_truth_secs
        {
            send_truth(&frame, socket, *to);
            let period_secs = 1.0 / self.fleet.config().truth_rate_hz;
            self.next_truth_secs += period_secs;
            if self.next_truth_secs <= frame.t_secs {
                self.next_truth_secs = frame.t_secs + period_secs;
            }
            sent = true;
        }
        let mut snap = lock(self.shard);
        snap.truth = frame;
        snap.counters = self.fleet.counters();
        snap.drive_changes = self.fleet.drive_changes();
        snap.truth_frames_sent += sent as u64;
        snap.long_steps += long_step as u64;
    }
}
