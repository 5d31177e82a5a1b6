//! `hwbridge`: mirrors the twin onto real GRITSBots. It registers physical robots
//! by MAC, sends each step's safe command over the GRITSBot UDP protocol, reads
//! their heartbeats, statuses and errors, tracks each link's health, takes their
//! poses from a tracker, and stops robots when something goes wrong: the twin
//! stalls, a pose goes stale, a link dies. As the twin's
//! [`Fleet`](twin_core::pipeline::Fleet) it puts physical robots into a mixed world
//! with virtual ones; on its own (the `hwbridge` binary) it replays commands from
//! another process or reports the robots' status.
//!
//! # Layout
//! - [`registry`]: the registry file: MAC to scene id and ports.
//! - [`config`]: the bridge's config file, its failsafe limits and defaults.
//! - [`bridge`]: [`Bridge`]: start, attach, `observe` / `command` / `finish`,
//!   reports.
//! - [`pose`]: the [`PoseSource`] trait, the UDP tracker feed, the
//!   in-process channel; newest-wins bookkeeping.
//! - [`report`]: [`BridgeReport`] and [`BridgeHandle`] (reports after the bridge
//!   went into a `Twin`).
//! - [`link`]: link health per robot: last heard, heartbeats, probes, round trip,
//!   loss rate.
//! - [`latency`]: the round-trip histogram (p50, p99, max).
//! - [`events`]: what happened and why (registrations, losses, stops, stalls).
//! - `net`: UDP sockets with large receive buffers, batched reads, waiting on sockets.
//! - [`priority`]: real-time scheduling of the command path (`realtime_priority`).
//! - `outbox`: datagrams decided under the state's lock, encoded and sent after it is
//!   released.
//! - `state`, `io`: the shared state and the I/O thread that runs the failsafes.
//! - [`emulated`]: dry runs against `gritsbot-emu` robots in-process.
//! - `fleet` (feature `twin`): the [`Fleet`](twin_core::pipeline::Fleet) impl.
//! - [`replay`]: the standalone command input (UDP JSON with step numbers).
//!
//! # Threads and time
//! An I/O thread receives the robots' datagrams and the pose feed and, every 5 ms,
//! re-evaluates every robot and runs the failsafes, so a stalled caller cannot
//! stop them. Between ticks it sleeps on its sockets and reads a burst of replies a
//! batch per system call. The caller's thread sends the commands (no hand-off on the
//! latency path): it decides the step's batch under the state's lock and, after
//! releasing it, encodes and sends it a few datagrams at a time (on Linux one
//! `sendmmsg` per 16), so the I/O thread takes the first replies in while the last
//! commands go out. `observe` paces the caller in real time (config `pace`).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bridge;
pub mod config;
pub mod emulated;
pub mod events;
#[cfg(feature = "twin")]
mod fleet;
mod io;
pub mod latency;
pub mod link;
mod net;
mod outbox;
pub mod pose;
pub mod priority;
pub mod registry;
pub mod replay;
pub mod report;
mod state;

pub use bridge::{Bridge, BridgeError, Observed, RobotPower};
pub use config::{BridgeConfig, ConfigError, DriveLimits, FailsafeLimits, PoseSettings};
pub use events::{Condition, Event, EventKind};
pub use link::{LinkHealth, LinkReport};
pub use outbox::send_datagrams;
pub use pose::{PoseKey, PoseObservation, PoseSource};
pub use registry::{Registry, RegistryEntry, RegistryError};
pub use report::{BridgeHandle, BridgeReport, RobotReport};
pub use state::{BridgeCounters, PROBES_AFTER_COMMANDS};
