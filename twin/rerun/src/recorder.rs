//! Recording a run as it happens: the MCAP log (on its own thread) and the
//! rerun recording, from the same per-step messages
//! ([`StepMessages::from_record`]).

use std::path::Path;
use std::time::Duration;

use twin_core::pipeline::{RunSummary, StepRecord};
use twin_core::scene::Scene;
use twin_record::schema::{RunEnd, RunInfo, seconds_to_ns};
use twin_record::{BackgroundWriter, Frame, LogOptions, LogWriter, StepMessages, check_events};

use crate::error::RerunError;
use crate::logger::FrameLogger;
use crate::target::{Targets, open};

/// The recorders of one run (either, both or none).
pub struct RunRecorder {
    info: RunInfo,
    log: Option<BackgroundWriter>,
    rerun: Option<FrameLogger>,
}

impl RunRecorder {
    /// Records nothing yet, for the run `info`.
    #[must_use]
    pub fn new(info: RunInfo) -> Self {
        Self {
            info,
            log: None,
            rerun: None,
        }
    }

    /// Also writes the MCAP log of `scene` to `path`.
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn with_log(
        mut self,
        path: &Path,
        scene: &Scene,
        options: LogOptions,
    ) -> Result<Self, RerunError> {
        let log = LogWriter::create(path, scene, self.info.clone(), options)?;
        self.log = Some(BackgroundWriter::spawn(log)?);
        Ok(self)
    }

    /// Also makes a rerun recording on `targets` (nothing if empty).
    ///
    /// # Errors
    /// The file cannot be created, or no viewer answers.
    pub fn with_rerun(mut self, targets: &Targets, scene: &Scene) -> Result<Self, RerunError> {
        if !targets.is_empty() {
            let rec = open(targets, &self.info)?;
            self.rerun = Some(FrameLogger::new(rec, &self.info, &scene.source)?);
        }
        Ok(self)
    }

    /// Whether anything is recorded.
    #[must_use]
    pub fn is_recording(&self) -> bool {
        self.log.is_some() || self.rerun.is_some()
    }

    /// Records one step.
    ///
    /// # Errors
    /// Writing fails.
    pub fn record(&mut self, record: &StepRecord) -> Result<(), RerunError> {
        if !self.is_recording() {
            return Ok(());
        }
        let Some(rerun) = &mut self.rerun else {
            // Only the log: the writer thread converts and encodes the step.
            if let Some(log) = &mut self.log {
                log.write_record(record)?;
            }
            return Ok(());
        };
        let messages = StepMessages::from_record(record, &self.info);
        if let Some(log) = &mut self.log {
            log.write_step(&messages)?;
        }
        rerun.log_frame(&Frame::from_messages(messages))?;
        Ok(())
    }

    /// Records what the run's script drew on its figure at `time_s`: a PNG
    /// of the arena `extent_m` `[x_min, x_max, y_min, y_max]` (the log only).
    ///
    /// # Errors
    /// Writing fails.
    pub fn record_figure(
        &mut self,
        time_s: f64,
        extent_m: [f64; 4],
        png: &[u8],
    ) -> Result<(), RerunError> {
        if let Some(log) = &mut self.log {
            log.write_figure(seconds_to_ns(time_s), extent_m, png.to_vec())?;
        }
        Ok(())
    }

    /// Records the end of the run and closes the files.
    ///
    /// # Errors
    /// Writing or flushing fails.
    pub fn finish(self, summary: &RunSummary) -> Result<(), RerunError> {
        if let Some(log) = self.log {
            log.finish(summary)?;
        }
        if let Some(mut rerun) = self.rerun {
            let end = RunEnd::new(summary);
            let events = check_events(&end, &self.info.scene.file, seconds_to_ns(end.sim_time_s));
            rerun.log_end(&end, &events)?;
            rerun.finish(Duration::from_secs(60))?;
        }
        Ok(())
    }
}
