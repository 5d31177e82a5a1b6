//! The bridge's I/O thread: receives the robots' datagrams, polls the pose source,
//! and every [`TICK`] re-evaluates every robot and runs the failsafes. It is what
//! stops the robots when the twin stalls, so it never waits on the twin.

use std::io::ErrorKind;
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use crate::pose::PoseSource;
use crate::state::{State, Wire};

/// How often the failsafes run.
pub const TICK: Duration = Duration::from_millis(5);
/// Longest wait for a datagram before the pose source is polled again.
pub const RECV_TIMEOUT: Duration = Duration::from_millis(1);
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
}

/// The thread's loop; returns when `shared.stop` is set.
pub(crate) fn run(shared: &Shared, socket: &UdpSocket, mut source: Option<Box<dyn PoseSource>>) {
    // Reports are at most 512 bytes; a longer datagram is cut and fails to parse.
    let mut buf = vec![0u8; 2048];
    let mut observations = Vec::new();
    let mut next_tick = Instant::now();
    let wire = Wire { socket };
    let _ = socket.set_read_timeout(Some(RECV_TIMEOUT));
    while !shared.stop.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => {
                let now = Instant::now();
                shared.lock().handle_datagram(&wire, &buf[..n], from, now);
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            // ICMP errors from a robot that went away, interrupted calls: keep going.
            Err(_) => {}
        }
        if let Some(src) = source.as_mut() {
            src.poll(&mut observations);
            if !observations.is_empty() {
                let mut state = shared.lock();
                state.offer_poses(&observations);
                state.pose_counters = src.counters();
                observations.clear();
            }
        }
        let now = Instant::now();
        if now >= next_tick {
            let mut state = shared.lock();
            state.evaluate(&wire, now);
            let slack = if state.armed {
                PROBE_SLACK
            } else {
                Duration::ZERO
            };
            state.maintain(&wire, now, slack);
            if let Some(src) = source.as_ref() {
                state.pose_counters = src.counters();
            }
            next_tick = now + TICK;
        }
    }
}
