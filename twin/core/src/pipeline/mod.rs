//! The step pipeline: sense -> control -> safety -> actuate -> physics ->
//! score, each stage timed.

mod fleet;
mod mixed;
mod record;
mod safety;
mod safety_status;
mod summary;
mod twin;

pub use crate::battery::ReportedPower;
pub use fleet::{Fleet, FleetRobot, Lost, TrackedPose};
pub use record::{Stage, StageTimes, StepRecord};
pub use safety::{
    ActiveRow, EffectiveSafety, SafetyLayer, SafetyOut, SafetyStage, testbed_settings,
};
pub use safety_status::{RowKind, SafetyStatus};
pub use summary::{BatterySummary, RobotSummary, RunSummary, SafetySummary};
pub use twin::{StepOptions, Twin, TwinError};
