//! What a bridge reports: every robot's condition, pose and link, the counters,
//! the events; through a [`BridgeHandle`] that stays valid after the bridge went
//! into a `Twin`.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::events::{Condition, Event};
use crate::io::Shared;
use crate::latency::LatencySummary;
use crate::link::LinkReport;
use crate::pose::SourceCounters;
use crate::state::BridgeCounters;

/// One robot in a [`BridgeReport`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotReport {
    /// Scene id.
    pub id: u32,
    /// MAC.
    pub mac: String,
    /// Where its datagrams come from.
    pub addr: Option<String>,
    /// Whether the run drives it.
    pub attached: bool,
    /// Its condition now.
    pub condition: Condition,
    /// Newest pose and its age (s).
    pub pose: Option<[f64; 3]>,
    /// Seconds since the newest pose arrived.
    pub pose_age_s: Option<f64>,
    /// The newest command sent `[v_mps, omega_radps]`.
    pub commanded: [f64; 2],
    /// Its link.
    pub link: LinkReport,
}

/// Everything the bridge knows, at one moment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeReport {
    /// Seconds since the bridge started.
    pub at_s: f64,
    /// Whether a run is on.
    pub armed: bool,
    /// Whether the twin is stalled (every robot held stopped).
    pub stalled: bool,
    /// Datagram and command counters.
    pub counters: BridgeCounters,
    /// What the pose source took in.
    pub pose_source: SourceCounters,
    /// Every registry robot, by id.
    pub robots: Vec<RobotReport>,
    /// Round trips of every answered probe: from the probe's send to the robot's
    /// answer reaching this host (the kernel's receive timestamp where there is
    /// one). The link's health: the probes go out after a step's commands, so this
    /// is not a command's latency.
    pub rtt: LatencySummary,
    /// How long the robots' datagrams waited in the bridge's socket before its
    /// I/O thread read them (not part of `rtt`).
    pub reply_read_delay: LatencySummary,
    /// Events not kept (the log is bounded).
    pub events_dropped: u64,
}

/// A cheap, cloneable view of a bridge's state.
#[derive(Clone)]
pub struct BridgeHandle {
    pub(crate) shared: Arc<Shared>,
    pub(crate) emulator: Option<Arc<gritsbot_emu::Emulator>>,
}

impl BridgeHandle {
    /// The in-process emulator of a dry run.
    #[must_use]
    pub fn emulator(&self) -> Option<&gritsbot_emu::Emulator> {
        self.emulator.as_deref()
    }

    /// Each registry robot's condition now, by id.
    #[must_use]
    pub fn conditions(&self) -> Vec<(u32, Condition)> {
        let state = self.shared.lock();
        let now = Instant::now();
        (0..state.robots.len())
            .map(|i| (state.robots[i].entry.id, state.condition_of(i, now)))
            .collect()
    }

    /// Every event so far, in order.
    #[must_use]
    pub fn events(&self) -> Vec<Event> {
        self.shared.lock().events.events().to_vec()
    }

    /// Everything the bridge knows now.
    #[must_use]
    pub fn report(&self) -> BridgeReport {
        let state = self.shared.lock();
        let now = Instant::now();
        let robots = (0..state.robots.len())
            .map(|i| {
                let r = &state.robots[i];
                RobotReport {
                    id: r.entry.id,
                    mac: r.entry.mac.to_string(),
                    addr: r.addr.map(|a| a.to_string()),
                    attached: r.attached,
                    condition: state.condition_of(i, now),
                    pose: r.pose.map(|p| p.pose),
                    pose_age_s: r.pose.map(|p| p.age_s(now)),
                    commanded: r.commanded,
                    link: r.link.report(now),
                }
            })
            .collect();
        BridgeReport {
            at_s: state.since_start_s(now),
            armed: state.armed,
            stalled: state.stalled_since.is_some(),
            counters: state.counters,
            pose_source: state.pose_counters,
            robots,
            rtt: state.rtt.summary(),
            reply_read_delay: state.reply_read_delay.summary(),
            events_dropped: state.events.dropped,
        }
    }
}
