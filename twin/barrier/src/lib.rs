//! Safety barrier certificates (placeholder docs, see below).

mod centralized;
mod cluster;
pub mod config;
mod decentralized;
pub mod filter;
mod grid;
pub mod json;
pub mod output;
mod planar;
mod polish;
mod qp;
mod rows;
mod working_set;

pub use config::{
    BarrierConfig, BarrierConfigBuilder, Boundary, ConfigError, DriveLimits, Dynamics, Mode,
    Obstacle, Profile,
};
pub use json::{JsonError, run_json};
pub use filter::{ACTIVE_TOL_MPS, InputError, MODIFIED_TOL_MPS, SafetyFilter};
pub use output::{
    ActiveConstraint, BrakeReason, ConstraintKind, Counters, FilterOutput, FilterStats,
    FilterStatus, SolveFailure, StageTimings, Wall,
};
