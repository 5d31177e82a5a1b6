//! The twin's simulation core: a physics-based digital twin of the
//! Robotarium swarm-robotics testbed.
//!
//! A [`Scene`](scene::Scene) read from TOML describes the arena, the robots,
//! the controller, the safety settings and the noise; a
//! [`Twin`](pipeline::Twin) runs it step by step through the pipeline
//!
//! ```text
//! sense -> control -> safety -> actuate -> physics -> score
//! ```
//!
//! in a rapier2d contact world, scoring damage and safety as the Robotarium
//! paper defines them. This crate has no graphics, recording or camera
//! dependencies; those live in their own crates.
//!
//! # Layout
//! - [`scene`]: the scene file format, its checks and precise errors;
//!   [`scene::bench`]: the benches' scenes (the crossing crowd).
//! - [`id`]: [`RobotId`], a robot's id as its scene names it, kept apart
//!   from its index (scene order).
//! - [`model`]: robot profiles, wheel limits, the simulation-to-hardware gap.
//! - [`world`]: the rapier2d contact world and its motors.
//! - [`control`]: the controller API, the registry, built-in controllers.
//! - [`pipeline`]: the step pipeline ([`Twin`](pipeline::Twin)), step
//!   records, run summaries, the safety stage.
//! - [`battery`]: the robots' batteries and the chargers (the firmware's
//!   own cell, charger and monitor).
//! - [`score`]: damage and safety scores.
//! - [`checks`]: the testbed simulator's end-of-run checks.
//! - [`proximity`]: closest pairs without all-pairs loops.
//! - [`sensors`]: neighbour sets of the communication graph and the
//!   emulated distance sensors (sense stage).
//! - [`noise`]: seeded random streams.
//! - [`digest`]: bit-exact digests of runs, for determinism tests.
//! - [`verify`]: Monte Carlo verification: expected damage and safety;
//!   [`verify::shard`]: verifications in shards and their merge.
//! - [`gap`]: calibration of the gap coefficients, trajectory error.

pub mod battery;
pub mod checks;
pub mod control;
pub mod digest;
pub mod gap;
pub mod id;
pub mod model;
pub mod noise;
pub mod pipeline;
pub mod proximity;
pub mod scene;
pub mod score;
pub mod sensors;
pub mod verify;
pub mod world;

pub use id::RobotId;
