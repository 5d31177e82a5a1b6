//! The log written on its own thread. The step loop either hands over a
//! copy of the step record ([`BackgroundWriter::write_record`]: the copy
//! is all it pays, the conversion, protobuf encoding, MCAP records, chunks
//! and file writes happen beside it) or encodes messages it already built
//! ([`BackgroundWriter::write_step`]). The file is the same as
//! [`LogWriter`]'s.

use std::io::{Seek, Write};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

use twin_core::pipeline::{RunSummary, StepRecord};

use crate::encoded::EncodedStep;
use crate::error::WriteError;
use crate::frame::StepMessages;
use crate::handoff::Batches;
use crate::schema::RunInfo;
use crate::writer::LogWriter;

/// Steps handed to the writer thread at once (see [`crate::handoff`]).
const BATCH_STEPS: usize = 16;
/// Batches that may wait for the writer thread before the run waits for it.
const QUEUE_BATCHES: usize = 8;

enum Job {
    Step(Box<EncodedStep>),
    Record(Box<StepRecord>),
    Figure {
        log_time_ns: u64,
        extent_m: [f64; 4],
        png: Vec<u8>,
    },
    Finish(Box<RunSummary>),
}

/// A [`LogWriter`] on a thread of its own.
pub struct BackgroundWriter {
    info: RunInfo,
    stage_times: bool,
    jobs: Batches<Job>,
    /// Buffers the writer is done with, for the next steps.
    spare: Receiver<Box<EncodedStep>>,
    /// Step records the writer is done with, for the next copies.
    spare_records: Receiver<Box<StepRecord>>,
    thread: Option<JoinHandle<Result<(), WriteError>>>,
}

fn work<W: Write + Seek>(
    mut log: LogWriter<W>,
    jobs: &Receiver<Vec<Job>>,
    spare: &Sender<Box<EncodedStep>>,
    spare_records: &Sender<Box<StepRecord>>,
) -> Result<(), WriteError> {
    let info = log.info().clone();
    let stage_times = log.writes_stage_times();
    let mut encoded = EncodedStep::default();
    while let Ok(batch) = jobs.recv() {
        for job in batch {
            match job {
                Job::Step(step) => {
                    log.write_encoded(&step)?;
                    let _ = spare.send(step);
                }
                Job::Record(record) => {
                    encoded.encode(&StepMessages::from_record(&record, &info), stage_times);
                    log.write_encoded(&encoded)?;
                    let _ = spare_records.send(record);
                }
                Job::Figure {
                    log_time_ns,
                    extent_m,
                    png,
                } => log.write_figure(log_time_ns, extent_m, &png)?,
                Job::Finish(summary) => {
                    log.finish(&summary)?;
                    return Ok(());
                }
            }
        }
    }
    // The run stopped without finishing: the writer's drop closes the file
    // with what it has.
    Ok(())
}

impl BackgroundWriter {
    /// Moves `log` to a new thread.
    ///
    /// # Errors
    /// The thread cannot be started.
    pub fn spawn<W: Write + Seek + Send + 'static>(log: LogWriter<W>) -> Result<Self, WriteError> {
        let info = log.info().clone();
        let stage_times = log.writes_stage_times();
        let (batches, jobs) = Batches::channel(BATCH_STEPS, QUEUE_BATCHES);
        let (give_back, spare) = channel();
        let (give_back_record, spare_records) = channel();
        let thread = std::thread::Builder::new()
            .name("twin-log".into())
            .spawn(move || work(log, &jobs, &give_back, &give_back_record))
            .map_err(|e| WriteError::Thread(e.to_string()))?;
        Ok(Self {
            info,
            stage_times,
            jobs: batches,
            spare,
            spare_records,
            thread: Some(thread),
        })
    }

    /// The run being logged.
    #[must_use]
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// The writer thread's error, once it has stopped.
    fn failure(&mut self) -> WriteError {
        self.jobs.close();
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => WriteError::Thread("the log writer thread panicked".into()),
            Some(Ok(Ok(()))) | None => WriteError::Closed,
        }
    }

    /// Queues `job`, handing the batch over when it is full or ends the run.
    fn send(&mut self, job: Job) -> Result<(), WriteError> {
        let last = matches!(job, Job::Finish(_));
        self.jobs.push(job, last).map_err(|_| self.failure())
    }

    /// Encodes one step and queues it.
    ///
    /// # Errors
    /// The writer thread failed (its error).
    pub fn write_step(&mut self, m: &StepMessages<'_>) -> Result<(), WriteError> {
        let mut step = self.spare.try_recv().unwrap_or_default();
        step.encode(m, self.stage_times);
        self.send(Job::Step(step))
    }

    /// Queues a copy of one step record; the writer thread converts and
    /// encodes it (the same bytes as [`BackgroundWriter::write_step`]).
    ///
    /// # Errors
    /// The writer thread failed (its error).
    pub fn write_record(&mut self, record: &StepRecord) -> Result<(), WriteError> {
        let mut copy = self.spare_records.try_recv().unwrap_or_default();
        copy.copy_from(record);
        self.send(Job::Record(copy))
    }

    /// Writes a figure of the run's script (see [`LogWriter::write_figure`]),
    /// after the steps handed over before it.
    ///
    /// # Errors
    /// The writer thread failed.
    pub fn write_figure(
        &mut self,
        log_time_ns: u64,
        extent_m: [f64; 4],
        png: Vec<u8>,
    ) -> Result<(), WriteError> {
        self.send(Job::Figure {
            log_time_ns,
            extent_m,
            png,
        })
    }

    /// Writes the end of the run, finishes the file and waits for the thread.
    ///
    /// # Errors
    /// Writing failed.
    pub fn finish(mut self, summary: &RunSummary) -> Result<(), WriteError> {
        self.send(Job::Finish(Box::new(summary.clone())))?;
        self.jobs.close();
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(WriteError::Thread("the log writer thread panicked".into())),
            None => Err(WriteError::Closed),
        }
    }
}

impl Drop for BackgroundWriter {
    /// Without [`BackgroundWriter::finish`] (a run that failed), the thread
    /// still closes the file with what it has.
    fn drop(&mut self) {
        // Hand over what is pending, so the file has every step queued.
        let _ = self.jobs.hand_over();
        self.jobs.close();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
