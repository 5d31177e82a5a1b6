//! Scene files: what a run simulates, read from TOML; [`bench`]: the
//! benches' scenes.

pub mod bench;
mod error;
mod load;
mod raw;
mod senses;
mod types;
mod values;

pub use error::SceneError;
pub use load::{DEFAULT_PROJECTION_DISTANCE_M, RPS_PROJECTION_DISTANCE_M};
pub use raw::{BarrierMode, BarrierProfile, BarrierSolver, ProfileName, RobotKind};
pub use types::{
    Arena, BatterySettings, Charger, ControllerSpec, DEFAULT_CHARGER_TOLERANCE_M, DamageThresholds,
    Network, NoiseModel, Obstacle, RobotSpec, SafetySettings, Scene, SensorSettings,
};
