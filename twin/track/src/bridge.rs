//! The camera pipeline as a pose source for `hwbridge` (feature `hwbridge`), so a mixed
//! experiment can observe its physical robots through the overhead camera instead of a
//! motion-capture feed.
//!
//! It lives here, not in hwbridge, so the bridge builds without OpenCV. [`camera_feed`]
//! makes a connected pair: the [`CameraFeed`] owns the [`Tracker`] and is fed frames (by
//! hand with [`CameraFeed::track`], or from a [`FrameSource`] on its own thread with
//! [`CameraFeed::spawn`]); the [`CameraPoseSource`] goes into
//! `hwbridge::Bridge::start_with_source` and hands each tracked pose to the bridge as a
//! `PoseObservation` keyed by robot id (= marker id), stamped with the frame's time so the
//! bridge keeps only the newest. Robots the tracker reports missing send nothing: the
//! bridge's staleness limit then stops them.

use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;
use std::time::Instant;

use hwbridge::pose::SourceCounters;
use hwbridge::{PoseKey, PoseObservation, PoseSource};

use crate::error::{Result, TrackError};
use crate::output::TrackedFrame;
use crate::source::{Frame, FrameSource};
use crate::tracker::Tracker;

enum Message {
    /// One frame was tracked.
    Frame,
    Pose(PoseObservation),
    /// Asks whether the receiver is still there.
    Ping,
}

/// The tracking half: frames in, observations out to the bridge.
pub struct CameraFeed {
    tracker: Tracker,
    tx: Sender<Message>,
    name: String,
}

/// The bridge's half, an `hwbridge::PoseSource`.
pub struct CameraPoseSource {
    rx: Receiver<Message>,
    counters: SourceCounters,
    name: String,
}

/// A connected pair; `name` says which camera in the bridge's reports.
#[must_use]
pub fn camera_feed(tracker: Tracker, name: &str) -> (CameraFeed, CameraPoseSource) {
    let (tx, rx) = mpsc::channel();
    (
        CameraFeed {
            tracker,
            tx,
            name: name.to_string(),
        },
        CameraPoseSource {
            rx,
            counters: SourceCounters::default(),
            name: format!("camera {name}"),
        },
    )
}

impl CameraFeed {
    /// Tracks one frame and sends its poses; returns the frame's result. Sending to a
    /// bridge that is gone is not an error (see [`CameraFeed::is_connected`]).
    pub fn track(&mut self, frame: &Frame) -> Result<TrackedFrame> {
        let tracked = self.tracker.track(frame)?;
        let now = Instant::now();
        let _ = self.tx.send(Message::Frame);
        for p in &tracked.poses {
            let _ = self.tx.send(Message::Pose(PoseObservation {
                key: PoseKey::Id(p.id),
                pose: [p.x_m, p.y_m, p.theta_rad],
                source_time_s: Some(p.t_s),
                received_at: now,
            }));
        }
        Ok(tracked)
    }

    /// Whether the bridge's half still exists.
    #[must_use]
    pub fn is_connected(&self) -> bool {
        self.tx.send(Message::Ping).is_ok()
    }

    /// Tracks every frame of the source `open` makes (on the new thread, so the source
    /// need not be `Send`) until it ends or the bridge is gone; the thread returns the
    /// number of frames tracked.
    pub fn spawn<F>(mut self, open: F) -> Result<JoinHandle<Result<u64>>>
    where
        F: FnOnce() -> Result<Box<dyn FrameSource>> + Send + 'static,
    {
        let name = self.name.clone();
        std::thread::Builder::new()
            .name(format!("camera {name}"))
            .spawn(move || {
                let mut source = open()?;
                let mut frames = 0;
                while let Some(frame) = source.next_frame()? {
                    self.track(&frame)?;
                    frames += 1;
                    if !self.is_connected() {
                        break;
                    }
                }
                Ok(frames)
            })
            .map_err(|e| TrackError::Source {
                source_name: name,
                reason: format!("cannot start the camera thread: {e}"),
            })
    }
}

impl PoseSource for CameraPoseSource {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn poll(&mut self, out: &mut Vec<PoseObservation>) {
        while let Ok(m) = self.rx.try_recv() {
            match m {
                Message::Frame => self.counters.frames += 1,
                Message::Ping => {}
                Message::Pose(obs) => {
                    self.counters.observations += 1;
                    out.push(obs);
                }
            }
        }
    }

    fn counters(&self) -> SourceCounters {
        self.counters
    }
}
