//! The emulator in real time: a thread that steps the [`Fleet`] at `tick_hz` against
//! the wall clock, publishes ground truth over UDP at `truth_rate_hz`, and keeps the
//! latest truth and counters for in-process readers. Between ticks it waits on every
//! robot's socket at once: a datagram wakes its robot, which reacts at once
//! ([`Fleet::serve`]) as the real firmware's loop would, instead of at its next tick.

use std::net::{SocketAddr, SocketAddrV4, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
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
    truth_frames_sent: u64,
    long_steps: u64,
}

struct Shared {
    stop: AtomicBool,
    snapshot: Mutex<Snapshot>,
    /// Injected freezes, by robot id: the thread applies them before its
    /// next step.
    frozen: Vec<AtomicBool>,
    /// Set when `frozen` changed.
    faults_changed: AtomicBool,
}

/// A running emulator. Dropping it stops the thread.
pub struct Emulator {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    robots: Vec<RobotInfo>,
    truth_from: Option<SocketAddr>,
}

impl Emulator {
    /// Validates the config, binds every socket (errors come back here, not from the
    /// thread), boots the robots and starts stepping them in real time.
    pub fn spawn(config: EmulatorConfig) -> Result<Emulator, EmuError> {
        let truth = match config.truth_to {
            Some(to) => {
                let socket = UdpSocket::bind(SocketAddrV4::new(config.bind_ip, 0))
                    .map_err(EmuError::Truth)?;
                Some((socket, to))
            }
            None => None,
        };
        let fleet = Fleet::new(config)?;
        let robots = fleet.robots();
        let truth_from = truth.as_ref().and_then(|(s, _)| s.local_addr().ok());
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            frozen: (0..robots.len()).map(|_| AtomicBool::new(false)).collect(),
            faults_changed: AtomicBool::new(false),
            snapshot: Mutex::new(Snapshot {
                truth: fleet.truth(),
                counters: fleet.counters(),
                ..Snapshot::default()
            }),
        });
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("gritsbot-emu".into())
            .spawn(move || run(fleet, truth, &thread_shared))
            .map_err(EmuError::Thread)?;
        Ok(Emulator {
            shared,
            thread: Some(thread),
            robots,
            truth_from,
        })
    }

    /// Every robot's id, MAC and socket address, by id.
    pub fn robots(&self) -> &[RobotInfo] {
        &self.robots
    }

    /// Where the ground-truth datagrams come from, if a stream was configured.
    pub fn truth_source(&self) -> Option<SocketAddr> {
        self.truth_from
    }

    /// The latest ground truth (updated every simulation step).
    pub fn truth(&self) -> TruthFrame {
        self.lock().truth.clone()
    }

    /// Every robot's firmware counters, by id (updated every step).
    pub fn counters(&self) -> Vec<Counters> {
        self.lock().counters.clone()
    }

    /// Ground-truth frames sent over UDP so far.
    pub fn truth_frames_sent(&self) -> u64 {
        self.lock().truth_frames_sent
    }

    /// Times the thread fell so far behind the wall clock that it integrated the
    /// backlog in one long step (a sign the machine is overloaded).
    pub fn long_steps(&self) -> u64 {
        self.lock().long_steps
    }

    /// Freezes robot `id`'s software, as the testbed's robots sometimes froze:
    /// it stops answering (no heartbeats, no replies) and stops driving (its
    /// steppers get no pulses). `false` has an operator power-cycle it: it
    /// reboots and registers again. Takes effect at the robots' next step.
    /// Returns false for an unknown `id`.
    pub fn set_frozen(&self, id: usize, frozen: bool) -> bool {
        let Some(f) = self.shared.frozen.get(id) else {
            return false;
        };
        f.store(frozen, Ordering::Relaxed);
        self.shared.faults_changed.store(true, Ordering::Release);
        true
    }

    /// Stops the robots' thread and waits for it.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Snapshot> {
        // The thread never panics while holding the lock; if it did, the data is
        // still a consistent snapshot.
        self.shared
            .snapshot
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }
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

/// The real-time loop's state: the fleet, the tick clock and the truth stream.
struct Runner<'a> {
    fleet: Fleet,
    truth: Option<(UdpSocket, SocketAddr)>,
    shared: &'a Shared,
    start: std::time::Instant,
    tick_micros: u64,
    steps: u64,
    next_truth_secs: f64,
}

fn run(fleet: Fleet, truth: Option<(UdpSocket, SocketAddr)>, shared: &Shared) {
    let tick_micros = (1e6 / fleet.config().tick_hz).round().max(1.0) as u64;
    let mut runner = Runner {
        fleet,
        truth,
        shared,
        start: std::time::Instant::now(),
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

    /// Applies freezes set through [`Emulator::set_frozen`].
    fn apply_faults(&mut self) {
        if self.shared.faults_changed.swap(false, Ordering::Acquire) {
            for (id, f) in self.shared.frozen.iter().enumerate() {
                let frozen = f.load(Ordering::Relaxed);
                if self.fleet.is_frozen(id) != frozen {
                    self.fleet.set_frozen(id, frozen);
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
        let mut snap = self
            .shared
            .snapshot
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        snap.truth = frame;
        snap.counters = self.fleet.counters();
        snap.truth_frames_sent += sent as u64;
        snap.long_steps += long_step as u64;
    }
}
