//! The messages of a log, one Rust type per schema.

mod foxglove;
mod run;
mod step;

pub use foxglove::{FRAME_ID, Log, LogLevel, Pose, PosesInFrame, Quaternion, Time, Vector3};
pub use run::{
    ArenaInfo, CheckCountsInfo, ChecksInfo, DamageInfo, FORMAT, ModelInfo, ObstacleInfo, RobotEnd,
    RobotInfo, RunEnd, RunInfo, SafetyInfo, SceneRef, VerdictInfo, seconds_to_ns,
};
pub use step::{
    ActiveConstraint, Barrier, Body, Commands, Contact, Contacts, Damage, RobotState, StageTimes,
    StepChecks,
};
