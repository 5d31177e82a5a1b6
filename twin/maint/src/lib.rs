//! Automated maintenance of the twin's testbed (issue 15).
//!
//! # Layout
//! - [`slots`]: the testbed's charger slots (where robots live).
//! - [`phase`]: running a maintenance phase's commands on any twin.
//! - [`drive`]: the drive-in from the chargers to an experiment's initial
//!   conditions (the testbed simulator's initialization phase).
//! - [`dock`]: the return to free chargers and docking within tolerance.
//! - [`select`]: which robots have charge enough for an experiment.
//! - [`watch`]: freezes, heartbeats, flat batteries during a cycle.
//! - [`fleet`]: the robots between experiments: pads, cells, service.
//! - [`cycle`]: one maintenance cycle (drive-in, experiment, docking).
//! - [`single`]: one experiment as a cycle: its robots on pads, its report.
//! - [`operate`]: continuous operation: cycles back to back, charging in
//!   between, injected faults, an operator's interventions.

pub mod cycle;
pub mod dock;
pub mod drive;
pub mod fleet;
pub mod operate;
pub mod phase;
pub mod select;
pub mod single;
pub mod slots;
pub mod watch;
