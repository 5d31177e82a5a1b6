//! A recording of a continuous operation (`twin operate`): every robot's
//! state of charge over the operation's simulated time, and the operator's
//! interventions as text, on the timeline `operation_time`.

use std::path::Path;
use std::time::Duration;

use re_sdk::RecordingStreamBuilder;
use re_sdk::sink::FileSink;
use re_sdk_types::archetypes::{Scalars, SeriesLines, TextLog};
use twin_core::RobotId;

use crate::RerunError;

/// The operation's timeline (simulated time).
pub const OPERATION_TIMELINE: &str = "operation_time";

/// Writes `path`: `battery/soc/robot_<id>` per robot from `trace` (time s,
/// each robot's state of charge, in `ids`' order) and `events/operator`
/// from `events` (time s, text).
///
/// # Errors
/// The file cannot be written.
pub fn save_operation(
    path: &Path,
    ids: &[RobotId],
    trace: &[(f64, Vec<f64>)],
    events: &[(f64, String)],
) -> Result<(), RerunError> {
    let sink = FileSink::new(path.to_path_buf()).map_err(|e| RerunError::Save {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let rec = RecordingStreamBuilder::new(crate::APPLICATION_ID)
        .recording_id(format!("twin-operate-{}", ids.len()))
        .set_sinks(vec![Box::new(sink) as Box<dyn re_sdk::sink::LogSink>])?;
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
    let names: Vec<String> = ids.iter().map(|id| format!("robot_{id}")).collect();
    for (id, name) in ids.iter().zip(&names) {
        rec.log_static(
            format!("battery/soc/{name}"),
            &SeriesLines::new()
                .with_names([name.as_str()])
                .with_colors([crate::style::robot(*id)]),
        )?;
    }
    for (t, soc) in trace {
        rec.set_duration_secs(OPERATION_TIMELINE, *t);
        for (name, s) in names.iter().zip(soc) {
            rec.log(format!("battery/soc/{name}"), &Scalars::single(*s))?;
        }
    }
    for (t, text) in events {
        rec.set_duration_secs(OPERATION_TIMELINE, *t);
        rec.log("events/operator", &TextLog::new(text.as_str()))?;
    }
    rec.flush_with_timeout(Duration::from_secs(30))
        .map_err(|e| RerunError::Flush(e.to_string()))?;
    Ok(())
}
