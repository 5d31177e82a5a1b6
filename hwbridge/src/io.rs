//! The bridge's I/O thread: receives the robots' datagrams, polls the pose source,
//! sends the probes that follow a step's commands
//! ([`PROBES_AFTER_COMMANDS`](crate::PROBES_AFTER_COMMANDS) later, or at its
//! next wake-up after that), and every [`TICK`] re-evaluates every robot and runs
//! the failsafes. It is what stops the robots when the twin stalls, so it never
//! waits on the twin.
//!
//! Between those it sleeps on the robot socket and the pose source's socket
//! ([`net::wait_readable`]), not on a short timeout: idle, it wakes only for its
//! ticks. A step's burst of replies is read a batch per system call and handled
//! under one lock ([`RecvBatch`]), each datagram at the moment it arrived.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use crate::net::{self, RecvBatch};
use crate::outbox::Outbox;
use crate::pose::PoseSource;
use crate::state::State;

/// How often the failsafes run.
pub const TICK: Duration = Duration::from_millis(5);
/// A pose source without a [`wait_handle`](crate::PoseSource::wait_handle) is
/// polled this often (its poses wait at most this long).
pub const POSE_POLL: Duration = Duration::from_millis(1);
/// While a run is on, the commanded robots' probes follow the steps; the tick sends
/// one only when it is this overdue (the twin is not commanding).
pub const PROBE_SLACK: Duration = Duration::from_millis(50);

/// What the thread and the caller share.
pub(crate) struct Shared {
    pub stop: AtomicBool,
    pub state: Mutex<State>,
}

impl Shared {
    pub fn lock(&self) -> MutexGuard<'_, State> {
        // Nothing panics while holding the lock; if something did, the state is
        // still usable (every update is a single assignment or counter).
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Runs `f` on the locked state, then sends what it queued, in order, with the
    /// lock released: the other thread goes on meanwhile (the I/O thread takes
    /// replies in while the caller's batch goes out). Sends the OS refused are
    /// counted.
    pub fn update<R>(&self, socket: &UdpSocket, f: impl FnOnce(&mut State) -> R) -> R {
        let (result, outbox) = {
            let mut state = self.lock();
            let result = f(&mut state);
            (result, std::mem::take(&mut state.outbox))
        };
        send(self, socket, &outbox);
        result
    }
}

fn send(shared: &Shared, socket: &UdpSocket, outbox: &Outbox) {
    if outbox.is_empty() {
        return;
    }
    let refused = outbox.send(socket);
    if refused > 0 {
        shared.lock().counters.send_failures += refused;
    }
}

/// The thread's loop; returns when `shared.stop` is set (seen within a [`TICK`]).
pub(crate) fn run(shared: &Shared, socket: &UdpSocket, mut source: Option<Box<dyn PoseSource>>) {
    let mut batch = RecvBatch::new();
    let mut observations = Vec::new();
    let mut next_tick = Instant::now();
    let mut next_pose_poll = next_tick;
    while !shared.stop.load(Ordering::Relaxed) {
        let handle = source.as_ref().and_then(|s| s.wait_handle());
        let polled = source.is_some() && handle.is_none();
        let probes_at = shared.lock().probes_after_commands_at;
        let mut wake_at = if polled {
            next_tick.min(next_pose_poll)
        } else {
            next_tick
        };
        if let Some(at) = probes_at {
            wake_at = wake_at.min(at);
        }
        let timeout = wake_at.saturating_duration_since(Instant::now());
        let (robots_ready, pose_ready) = net::wait_readable(socket, handle, timeout);
        if robots_ready {
            // A burst larger than one batch: the next wait returns at once.
            if batch.read(socket).is_ok() {
                shared.update(socket, |state| {
                    for d in batch.datagrams() {
                        state.reply_read_delay.record(d.read_delay().as_secs_f64());
                        state.handle_datagram(d.bytes, d.from, d.arrived);
                    }
                });
            }
            // Otherwise nothing after all, or an ICMP error from a robot that went
            // away (read once, then gone): keep going.
        }
        let now = Instant::now();
        if probes_at.is_some_and(|at| now >= at) {
            shared.update(socket, |state| state.send_probes_after_commands(now));
        }
        let poll_due = if polled {
            now >= next_pose_poll
        } else {
            pose_ready
        };
        if let Some(src) = source.as_mut().filter(|_| poll_due) {
            next_pose_poll = now + POSE_POLL;
            src.poll(&mut observations);
            if !observations.is_empty() {
                let mut state = shared.lock();
                state.offer_poses(&observations);
                state.pose_counters = src.counters();
                observations.clear();
            }
        }
        if now >= next_tick {
            shared.update(socket, |state| {
                state.evaluate(now);
                let slack = if state.armed {
                    PROBE_SLACK
                } else {
                    Duration::ZERO
                };
                state.maintain(now, slack);
                if let Some(src) = source.as_ref() {
                    state.pose_counters = src.counters();
                }
            });
            next_tick = now + TICK;
        }
    }
}
