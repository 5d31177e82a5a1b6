//! Where physical robots' poses come from: one trait, [`PoseSource`], for a
//! motion-capture style UDP feed ([`TrackerFeed`]), poses pushed in-process
//! ([`ChannelSource`]: tests, and the camera tracker when it lands), or anything else.
//!
//! A source hands out [`PoseObservation`]s keyed by robot id or MAC, with the
//! source's timestamp where it has one. The bridge keeps each robot's newest
//! ([`LatestPose::offer`]): an observation older than the one it holds (reordered or
//! repeated) is dropped and counted, and a pose that is not refreshed within the
//! staleness limit makes the robot lost.

mod channel;
mod tracker;

use std::time::Instant;

use firmware::MacAddress;

pub use channel::{ChannelSource, PoseSender, channel};
pub use tracker::{TrackerFeed, parse_tracker_frame};

/// Which robot an observation is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseKey {
    /// The scene's robot id.
    Id(u32),
    /// The robot's MAC (the emulator's ground truth carries it).
    Mac(MacAddress),
}

/// One observed pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseObservation {
    /// Which robot.
    pub key: PoseKey,
    /// `[x_m, y_m, theta_rad]` in the arena frame.
    pub pose: [f64; 3],
    /// The source's timestamp (s, in the source's own clock), if it sends one: it
    /// orders observations, so reordered datagrams are recognised.
    pub source_time_s: Option<f64>,
    /// When it arrived here.
    pub received_at: Instant,
}

/// What a source has taken in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SourceCounters {
    /// Frames (datagrams, messages) received.
    pub frames: u64,
    /// Observations handed out.
    pub observations: u64,
    /// Frames or entries dropped as malformed (not the expected shape, non-finite).
    pub malformed: u64,
}

/// What the I/O thread can sleep on until a source has something: a file
/// descriptor that turns readable (a socket).
#[cfg(unix)]
pub type WaitHandle<'a> = std::os::fd::BorrowedFd<'a>;
/// What the I/O thread can sleep on until a source has something (nothing here).
#[cfg(not(unix))]
pub type WaitHandle<'a> = std::marker::PhantomData<&'a ()>;

/// A source of observed poses. The bridge's I/O thread polls it when its
/// [`wait_handle`](Self::wait_handle) turns readable, or about once per millisecond
/// if it has none; `poll` must not block.
pub trait PoseSource: Send {
    /// A short name for reports (`tracker 0.0.0.0:5555`).
    fn name(&self) -> String;

    /// Appends every observation that arrived since the last call to `out`.
    fn poll(&mut self, out: &mut Vec<PoseObservation>);

    /// What it has taken in so far.
    fn counters(&self) -> SourceCounters;

    /// A descriptor that turns readable when observations arrive, so the I/O
    /// thread sleeps until then instead of polling; `None` (the default): polled
    /// every millisecond.
    fn wait_handle(&self) -> Option<WaitHandle<'_>> {
        None
    }
}

/// A robot's newest observed pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatestPose {
    /// `[x_m, y_m, theta_rad]`.
    pub pose: [f64; 3],
    /// The source's timestamp (s), if any.
    pub source_time_s: Option<f64>,
    /// When it arrived.
    pub received_at: Instant,
}

impl LatestPose {
    /// Takes `obs` into `slot` if it is newer than what `slot` holds; returns whether
    /// it did. Newer means a later source timestamp when both have one, a later
    /// arrival otherwise.
    pub fn offer(slot: &mut Option<LatestPose>, obs: &PoseObservation) -> bool {
        if let Some(held) = slot {
            let newer = match (held.source_time_s, obs.source_time_s) {
                (Some(a), Some(b)) => b > a,
                _ => obs.received_at >= held.received_at,
            };
            if !newer {
                return false;
            }
        }
        *slot = Some(LatestPose {
            pose: obs.pose,
            source_time_s: obs.source_time_s,
            received_at: obs.received_at,
        });
        true
    }

    /// Seconds since it arrived.
    #[must_use]
    pub fn age_s(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.received_at)
            .as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn obs(t: Option<f64>, at: Instant, x: f64) -> PoseObservation {
        PoseObservation {
            key: PoseKey::Id(1),
            pose: [x, 0.0, 0.0],
            source_time_s: t,
            received_at: at,
        }
    }

    #[test]
    fn only_the_newest_observation_counts() {
        let t0 = Instant::now();
        let t1 = t0 + Duration::from_millis(10);
        let mut slot = None;
        assert!(LatestPose::offer(&mut slot, &obs(Some(2.0), t0, 1.0)));
        // Reordered: an older source time arriving later is dropped.
        assert!(!LatestPose::offer(&mut slot, &obs(Some(1.9), t1, 9.0)));
        // Repeated: the same source time is not news either.
        assert!(!LatestPose::offer(&mut slot, &obs(Some(2.0), t1, 9.0)));
        assert_eq!(slot.unwrap().pose[0], 1.0);
        assert!(LatestPose::offer(&mut slot, &obs(Some(2.1), t1, 3.0)));
        assert_eq!(slot.unwrap().pose[0], 3.0);
        assert!((slot.unwrap().age_s(t1 + Duration::from_millis(5)) - 0.005).abs() < 1e-9);
        // Without timestamps, arrival order decides.
        let mut slot = None;
        assert!(LatestPose::offer(&mut slot, &obs(None, t1, 1.0)));
        assert!(!LatestPose::offer(&mut slot, &obs(None, t0, 2.0)));
    }
}
