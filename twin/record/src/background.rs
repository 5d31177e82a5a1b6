//! The log written on its own thread: the step loop encodes each step
//! (protobuf, a few microseconds) and hands the bytes over; the MCAP
//! records, chunks and file writes happen beside it. The file is the same
//! as [`LogWriter`]'s.

use std::io::{Seek, Write};
use std::sync::mpsc::{Receiver, Sender, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use twin_core::pipeline::{RunSummary, StepRecord};

use crate::encoded::EncodedStep;
use crate::error::WriteError;
use crate::frame::StepMessages;
use crate::schema::RunInfo;
use crate::writer::LogWriter;

/// Steps that may wait for the writer thread before the run waits for it.
const QUEUE_STEPS: usize = 128;

enum Job {
    Step(Box<EncodedStep>),
    Finish(Box<RunSummary>),
}

/// A [`LogWriter`] on a thread of its own.
pub struct BackgroundWriter {
    info: RunInfo,
    stage_times: bool,
    tx: Option<SyncSender<Job>>,
    /// Buffers the writer is done with, for the next steps.
    spare: Receiver<Box<EncodedStep>>,
    thread: Option<JoinHandle<Result<(), WriteError>>>,
}

fn work<W: Write + Seek>(
    mut log: LogWriter<W>,
    jobs: &Receiver<Job>,
    spare: &Sender<Box<EncodedStep>>,
) -> Result<(), WriteError> {
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Step(step) => {
                log.write_encoded(&step)?;
                let _ = spare.send(step);
            }
            Job::Finish(summary) => {
                log.finish(&summary)?;
                return Ok(());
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
        let (tx, jobs) = sync_channel(QUEUE_STEPS);
        let (give_back, spare) = channel();
        let thread = std::thread::Builder::new()
            .name("twin-log".into())
            .spawn(move || work(log, &jobs, &give_back))
            .map_err(|e| WriteError::Thread(e.to_string()))?;
        Ok(Self {
            info,
            stage_times,
            tx: Some(tx),
            spare,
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
        self.tx = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            Some(Err(_)) => WriteError::Thread("the log writer thread panicked".into()),
            Some(Ok(Ok(()))) | None => WriteError::Closed,
        }
    }

    fn send(&mut self, job: Job) -> Result<(), WriteError> {
        let sent = self.tx.as_ref().is_some_and(|tx| tx.send(job).is_ok());
        if sent { Ok(()) } else { Err(self.failure()) }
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

    /// Encodes one step record and queues it.
    ///
    /// # Errors
    /// The writer thread failed (its error).
    pub fn write_record(&mut self, record: &StepRecord) -> Result<(), WriteError> {
        let m = StepMessages::from_record(record, &self.info);
        self.write_step(&m)
    }

    /// Writes the end of the run, finishes the file and waits for the thread.
    ///
    /// # Errors
    /// Writing failed.
    pub fn finish(mut self, summary: &RunSummary) -> Result<(), WriteError> {
        self.send(Job::Finish(Box::new(summary.clone())))?;
        self.tx = None;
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
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
