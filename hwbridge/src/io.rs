//! The bridge's I/O thread: receives the robots' datagrams, polls the pose source,
//! and every [`TICK`] re-evaluates every robot and runs the failsafes. It is what
//! stops the robots when the twin stalls, so it never waits on the twin.

use std::io::ErrorKind;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use crate::outbox::Outbox;
use crate::pose::PoseSource;
use crate::state::State;

/// How often the failsafes run.
pub const TICK: Duration = Duration::from_millis(5);
/// Longest wait for a datagram before the pose source is polled again.
pub const RECV_TIMEOUT: Duration = Duration::from_millis(1);
/// The pose source is polled at most this often (a step's burst of replies does
/// not each pay for a look at the pose feed; poses wait at most this long).
pub const POSE_POLL: Duration = RECV_TIMEOUT;
/// While a run is on, probes ride with the commands; the thread sends one only
/// when it is this overdue (the twin is not commanding).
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

/// The thread's loop; returns when `shared.stop` is set.
pub(crate) fn run(shared: &Shared, socket: &UdpSocket, mut source: Option<Box<dyn PoseSource>>) {
    // Reports are at most 512 bytes; a longer datagram is cut and fails to parse.
    let mut buf = vec![0u8; 2048];
    let mut observations = Vec::new();
    let mut next_tick = Instant::now();
    let mut next_pose_poll = next_tick;
    let _ = socket.set_read_timeout(Some(RECV_TIMEOUT));
    while !shared.stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => {
                let now = Instant::now();
                shared.update(socket, |state| state.handle_datagram(&buf[..n], from, now));
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            // ICMP errors from a robot that went away, interrupted calls: keep going.
            Err(_) => {}
        }
        let now = Instant::now();
        if let Some(src) = source.as_mut().filter(|_| now >= next_pose_poll) {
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
