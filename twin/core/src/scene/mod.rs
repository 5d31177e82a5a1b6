//! Scene files: what a run simulates, read from TOML.

mod error;
mod load;
mod raw;
mod types;
mod values;

pub use error::SceneError;
pub use raw::{BarrierMode, BarrierProfile, ProfileName, RobotKind};
pub use types::{
    Arena, ControllerSpec, DamageThresholds, NoiseModel, Obstacle, RobotSpec, SafetySettings, Scene,
};
