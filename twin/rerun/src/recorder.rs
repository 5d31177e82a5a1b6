//! Recording a run as it happens: the MCAP log and the rerun recording,
//! each on a thread of its own, from the same per-step messages
//! ([`StepMessages::from_record`]). The step loop hands each a copy of the
//! step record; the conversion, encoding and logging happen beside it.

use std::path::Path;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::Duration;

use twin_core::pipeline::{RunSummary, StepRecord};
use twin_core::scene::Scene;
use twin_record::handoff::Batches;
use twin_record::schema::{RunEnd, RunInfo, seconds_to_ns};
use twin_record::{BackgroundWriter, Frame, LogOptions, LogWriter, StepMessages, check_events};

use crate::error::RerunError;
use crate::logger::FrameLogger;
use crate::target::{Targets, open};

/// Steps handed to the rerun thread at once (see [`twin_record::handoff`]):
/// a live viewer sees the run at most this many steps late.
const RERUN_BATCH_STEPS: usize = 4;
/// Batches that may wait for the rerun thread before the run waits for it.
const RERUN_QUEUE_BATCHES: usize = 32;

enum RerunJob {
    Record(Box<StepRecord>),
    Finish(Box<RunSummary>),
}

/// A [`FrameLogger`] on a thread of its own, fed copies of the step
/// records.
struct RerunThread {
    jobs: Batches<RerunJob>,
    /// Step records the thread is done with, for the next copies.
    spare: Receiver<Box<StepRecord>>,
    thread: Option<JoinHandle<Result<(), RerunError>>>,
}

fn log_frames(
    mut logger: FrameLogger,
    info: &RunInfo,
    jobs: &Receiver<Vec<RerunJob>>,
    spare: &Sender<Box<StepRecord>>,
) -> Result<(), RerunError> {
    while let Ok(batch) = jobs.recv() {
        for job in batch {
            match job {
                RerunJob::Record(record) => {
                    let messages = StepMessages::from_record(&record, info);
                    logger.log_frame(&Frame::from_messages(messages))?;
                    let _ = spare.send(record);
                }
                RerunJob::Finish(summary) => {
                    let end = RunEnd::new(&summary);
                    let events =
                        check_events(&end, &info.scene.file, seconds_to_ns(end.sim_time_s));
                    logger.log_end(&end, &events)?;
                    logger.finish(Duration::from_secs(60))?;
                    return Ok(());
                }
            }
        }
    }
    // The run stopped without finishing: dropping the logger flushes the
    // stream with what it has.
    Ok(())
}

impl RerunThread {
    fn spawn(logger: FrameLogger, info: RunInfo) -> Result<Self, RerunError> {
        let (batches, jobs) = Batches::channel(RERUN_BATCH_STEPS, RERUN_QUEUE_BATCHES);
        let (give_back, spare) = channel();
        let thread = std::thread::Builder::new()
            .name("twin-rerun".into())
            .spawn(move || log_frames(logger, &info, &jobs, &give_back))
            .map_err(|e| RerunError::Thread(format!("cannot start the rerun thread: {e}")))?;
        Ok(Self {
            jobs: batches,
            spare,
            thread: Some(thread),
        })
    }

    /// The thread's result, once it has stopped (its error, if it failed).
    fn join(&mut self) -> Result<(), RerunError> {
        self.jobs.close();
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(RerunError::Thread("the rerun thread panicked".into())),
            None => Ok(()),
        }
    }

    /// Queues `job`, handing the batch over when it is full or ends the run.
    fn send(&mut self, job: RerunJob) -> Result<(), RerunError> {
        let last = matches!(job, RerunJob::Finish(_));
        if self.jobs.push(job, last).is_ok() {
            return Ok(());
        }
        // The thread stopped: its error says why.
        self.join()?;
        Err(RerunError::Thread("the rerun thread stopped".into()))
    }

    fn record(&mut self, record: &StepRecord) -> Result<(), RerunError> {
        let mut copy = self.spare.try_recv().unwrap_or_default();
        copy.copy_from(record);
        self.send(RerunJob::Record(copy))
    }

    fn finish(mut self, summary: &RunSummary) -> Result<(), RerunError> {
        self.send(RerunJob::Finish(Box::new(summary.clone())))?;
        self.join()
    }
}

impl Drop for RerunThread {
    /// Without [`RerunThread::finish`] (a run that failed), the thread still
    /// logs every step queued and flushes the stream.
    fn drop(&mut self) {
        let _ = self.jobs.hand_over();
        let _ = self.join();
    }
}

/// The recorders of one run (either, both or none).
pub struct RunRecorder {
    info: RunInfo,
    log: Option<BackgroundWriter>,
    rerun: Option<RerunThread>,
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
            let logger = FrameLogger::new(rec, &self.info, &scene.source)?;
            self.rerun = Some(RerunThread::spawn(logger, self.info.clone())?);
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
        if let Some(log) = &mut self.log {
            log.write_record(record)?;
        }
        if let Some(rerun) = &mut self.rerun {
            rerun.record(record)?;
        }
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
        if let Some(rerun) = self.rerun {
            rerun.finish(summary)?;
        }
        Ok(())
    }
}
