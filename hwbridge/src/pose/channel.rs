//! Poses pushed in-process: a [`PoseSender`] any thread can hold (a camera
//! tracker, a test) and the [`ChannelSource`] the bridge polls.

use std::sync::mpsc::{self, Receiver, Sender};
use std::time::Instant;

use super::{PoseKey, PoseObservation, PoseSource, SourceCounters};

/// The sending half: cheap to clone.
#[derive(Clone)]
pub struct PoseSender {
    tx: Sender<PoseObservation>,
}

impl PoseSender {
    /// Hands over an observation of `key` stamped now; returns false once the bridge
    /// is gone.
    pub fn send(&self, key: PoseKey, pose: [f64; 3], source_time_s: Option<f64>) -> bool {
        self.tx
            .send(PoseObservation {
                key,
                pose,
                source_time_s,
                received_at: Instant::now(),
            })
            .is_ok()
    }

    /// Hands over a complete observation (its own arrival time).
    pub fn send_observation(&self, obs: PoseObservation) -> bool {
        self.tx.send(obs).is_ok()
    }
}

/// The receiving half, a [`PoseSource`].
pub struct ChannelSource {
    rx: Receiver<PoseObservation>,
    counters: SourceCounters,
}

/// A connected pair.
#[must_use]
pub fn channel() -> (PoseSender, ChannelSource) {
    let (tx, rx) = mpsc::channel();
    (
        PoseSender { tx },
        ChannelSource {
            rx,
            counters: SourceCounters::default(),
        },
    )
}

impl PoseSource for ChannelSource {
    fn name(&self) -> String {
        "channel".into()
    }

    fn poll(&mut self, out: &mut Vec<PoseObservation>) {
        while let Ok(obs) = self.rx.try_recv() {
            self.counters.frames += 1;
            if obs.pose.iter().all(|v| v.is_finite()) {
                self.counters.observations += 1;
                out.push(obs);
            } else {
                self.counters.malformed += 1;
            }
        }
    }

    fn counters(&self) -> SourceCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_finite_poses_and_counts_the_rest() {
        let (tx, mut rx) = channel();
        assert!(tx.send(PoseKey::Id(2), [0.1, 0.2, 0.3], Some(1.0)));
        assert!(tx.send(PoseKey::Id(2), [f64::NAN, 0.0, 0.0], None));
        let mut out = Vec::new();
        rx.poll(&mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].pose, [0.1, 0.2, 0.3]);
        assert_eq!(rx.counters().malformed, 1);
        drop(rx);
        assert!(!tx.send(PoseKey::Id(2), [0.0; 3], None));
    }
}
