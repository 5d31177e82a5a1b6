//! The messages of a log, one Rust type per schema.

mod foxglove;
mod run;
mod step;

pub use foxglove::{FRAME_ID, Log, LogLevel, Pose, PosesInFrame, Quaternion, Time, Vector3};
pub use run::{
    ArenaInfo, BatteryInfo, ChargerInfo, CheckCountsInfo, ChecksInfo, DamageInfo, FORMAT,
    ModelInfo, ObstacleInfo, RobotEnd, RobotInfo, RunEnd, RunInfo, SafetyInfo, SceneRef,
    VerdictInfo, seconds_to_ns,
};
pub use step::{
    ActiveConstraint, Barrier, Battery, Body, ChargerState, Commands, Contact, Contacts, Damage,
    PowerEventInfo, RobotState, StageTimes, StepChecks,
};
