//! Following a job array to its end: submit the tasks, watch their
//! outputs, ask the scheduler how they are, resubmit the ones that failed
//! or were lost (a bounded number of times), stop when every output is
//! there.
//!
//! A task is done when its output is there and is the job's (the
//! [`Outputs`] say so), whatever the scheduler says: outputs are watched
//! often (cheap), the scheduler is asked less often. A task is failed when
//! the scheduler says it ended otherwise than completed (`FAILED`,
//! `CANCELLED`, `TIMEOUT`, ...) without its output, or when it has been
//! completed without its output, or unknown to the scheduler (a pending
//! task cancelled vanishes from `squeue`; ended ones are forgotten after
//! `MinJobAge`), for `settle` queries in a row: a shared file system may
//! show a file late. An output that is there but not the job's (its input
//! was edited while the job ran) stops everything: retrying cannot help.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::scheduler::{JobId, Scheduler, SchedulerError, TaskState};

/// Time, injected: tests move it instead of sleeping.
pub trait Clock {
    /// Time since some fixed start.
    fn now(&self) -> Duration;
    fn sleep(&self, d: Duration);
}

/// The wall clock.
#[derive(Debug)]
pub struct SystemClock(Instant);

impl Default for SystemClock {
    fn default() -> Self {
        Self(Instant::now())
    }
}

impl Clock for SystemClock {
    fn now(&self) -> Duration {
        self.0.elapsed()
    }
    fn sleep(&self, d: Duration) {
        std::thread::sleep(d);
    }
}

/// What a task's output is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Output {
    /// Not there (or not whole yet).
    Missing,
    /// There, and the job's.
    Done,
    /// There, but another job's (another input, seed, size...): why.
    Foreign(String),
    /// Not there, and the task's command said why: it exited with this
    /// status (a bad input, a script that fails). An answer, not a lost
    /// task: running it again would end the same way, so the array stops.
    Exited(i32),
}

/// Removes the files among `paths` that are there (for
/// [`Outputs::discard`]: a task's output and its exit status).
///
/// # Errors
/// A file that is there cannot be removed.
pub fn remove_files<const N: usize>(paths: [Option<std::path::PathBuf>; N]) -> std::io::Result<()> {
    for path in paths.into_iter().flatten() {
        match std::fs::remove_file(path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    Ok(())
}

/// The exit status a task's script wrote in `path` (see
/// [`BatchScript::status_dir`](crate::BatchScript::status_dir)): `None`
/// when there is none yet, or when the command was killed by a signal
/// (128 + n: cancelled, timed out, its node went down), which makes the
/// task lost, not answered.
#[must_use]
pub fn exit_status(path: &Path) -> Option<i32> {
    let status: i32 = std::fs::read_to_string(path).ok()?.trim().parse().ok()?;
    (status < 128).then_some(status)
}

/// The tasks' outputs, as the driver sees them.
pub trait Outputs {
    fn check(&self, task: usize) -> Output;
    /// Removes a foreign output (or an earlier job's exit status) found
    /// before the job starts (the task would overwrite it anyway).
    fn discard(&self, task: usize) -> std::io::Result<()>;
}

/// How to follow an array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FollowOptions {
    /// Between two scheduler queries.
    pub poll: Duration,
    /// Between two looks at the outputs.
    pub watch: Duration,
    /// Resubmissions a task may have after its first submission.
    pub retries: u32,
    /// Queries in a row a task may be completed without output, or unknown
    /// to the scheduler, before it counts as lost.
    pub settle: u32,
    /// Failed queries in a row before the driver gives up.
    pub unreachable: u32,
}

impl Default for FollowOptions {
    fn default() -> Self {
        Self {
            poll: Duration::from_secs(10),
            watch: Duration::from_secs(1),
            retries: 3,
            settle: 2,
            unreachable: 30,
        }
    }
}

/// Counts of the array's tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    pub total: usize,
    pub done: usize,
    pub running: usize,
    /// Waiting, or not seen running yet.
    pub pending: usize,
    /// Resubmissions so far.
    pub resubmitted: usize,
    pub given_up: usize,
}

/// What happened, as it happens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Event {
    /// Outputs of these tasks were already there (an earlier job's): kept,
    /// not run again.
    Kept {
        tasks: Vec<usize>,
    },
    /// A foreign output found before the job started was removed.
    Discarded {
        task: usize,
        why: String,
    },
    Submitted {
        job: JobId,
        tasks: Vec<usize>,
    },
    Done {
        task: usize,
    },
    /// A task failed or was lost and is resubmitted: its `attempt`-th
    /// submission of at most `of`.
    Resubmitting {
        task: usize,
        why: String,
        attempt: u32,
        of: u32,
    },
    /// A task failed on its last allowed attempt.
    GaveUp {
        task: usize,
        why: String,
    },
    /// A scheduler query failed (the driver tries again).
    Unreachable {
        error: String,
    },
    Progress(Progress),
}

/// How an array went.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Report {
    /// Every submission's job id, in order.
    pub jobs: Vec<JobId>,
    /// Tasks whose outputs were already there.
    pub kept: Vec<usize>,
    /// Each resubmission: the task and why.
    pub resubmitted: Vec<(usize, String)>,
}

/// Why an array could not be finished.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    #[error("cannot submit the job array: {0}")]
    Submit(SchedulerError),
    #[error(
        "the scheduler did not answer {polls} queries in a row (last: {last}); the job(s) {} may still run",
        list(jobs)
    )]
    Unreachable {
        polls: u32,
        last: SchedulerError,
        jobs: Vec<JobId>,
    },
    #[error("{} task(s) failed on every attempt: {}", failed.len(), failed.iter().map(|(k, w)| format!("task {k}: {w}")).collect::<Vec<_>>().join("; "))]
    Failed {
        failed: Vec<(usize, String)>,
        jobs: Vec<JobId>,
    },
    #[error(
        "the output of task {task} is not this job's: {why}; was the input edited while the job ran? The job was cancelled"
    )]
    Foreign { task: usize, why: String },
    #[error("cannot remove the stale output of task {task}: {source}")]
    Discard { task: usize, source: std::io::Error },
    #[error(
        "task {task} (job {job}) ended with exit status {status} without its output; the rest was cancelled"
    )]
    Exited {
        task: usize,
        job: JobId,
        status: i32,
    },
}

fn list(jobs: &[JobId]) -> String {
    jobs.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Slot {
    /// Submitted as a task of `job`, last seen `state` (`None`: not listed).
    Out {
        job: JobId,
        state: Option<TaskState>,
        strikes: u32,
    },
    Done,
    GaveUp(String),
}

struct Driver<'a> {
    script: &'a Path,
    sched: &'a dyn Scheduler,
    outputs: &'a dyn Outputs,
    opts: &'a FollowOptions,
    on_event: &'a mut dyn FnMut(&Event),
    slots: Vec<Slot>,
    attempts: Vec<u32>,
    report: Report,
}

impl Driver<'_> {
    fn submit(&mut self, tasks: Vec<usize>) -> Result<(), DriverError> {
        let job = self
            .sched
            .submit(self.script, &tasks)
            .map_err(DriverError::Submit)?;
        for &k in &tasks {
            self.slots[k] = Slot::Out {
                job,
                state: None,
                strikes: 0,
            };
            self.attempts[k] += 1;
        }
        self.report.jobs.push(job);
        (self.on_event)(&Event::Submitted { job, tasks });
        Ok(())
    }

    fn progress(&self) -> Progress {
        let mut p = Progress {
            total: self.slots.len(),
            resubmitted: self.report.resubmitted.len(),
            ..Progress::default()
        };
        for s in &self.slots {
            match s {
                Slot::Done => p.done += 1,
                Slot::GaveUp(_) => p.given_up += 1,
                Slot::Out {
                    state: Some(TaskState::Running),
                    ..
                } => p.running += 1,
                Slot::Out { .. } => p.pending += 1,
            }
        }
        p
    }

    fn outstanding(&self) -> Vec<usize> {
        (0..self.slots.len())
            .filter(|&k| matches!(self.slots[k], Slot::Out { .. }))
            .collect()
    }

    /// Looks at task `k`'s output: `Ok(true)` once it is done.
    fn look(&mut self, k: usize) -> Result<bool, DriverError> {
        match self.outputs.check(k) {
            Output::Done => {
                self.slots[k] = Slot::Done;
                (self.on_event)(&Event::Done { task: k });
                Ok(true)
            }
            Output::Missing => Ok(false),
            Output::Foreign(why) => {
                let _ = self.sched.cancel(&self.report.jobs);
                Err(DriverError::Foreign { task: k, why })
            }
            Output::Exited(status) => {
                let _ = self.sched.cancel(&self.report.jobs);
                let job = match &self.slots[k] {
                    Slot::Out { job, .. } => *job,
                    _ => JobId(0),
                };
                Err(DriverError::Exited {
                    task: k,
                    job,
                    status,
                })
            }
        }
    }

    /// One scheduler query and what follows from it: lost tasks
    /// resubmitted or given up.
    fn query(&mut self, failures: &mut u32) -> Result<(), DriverError> {
        let records = match self.sched.tasks(&self.report.jobs) {
            Ok(r) => {
                *failures = 0;
                r
            }
            Err(e) => {
                *failures += 1;
                (self.on_event)(&Event::Unreachable {
                    error: e.to_string(),
                });
                if *failures >= self.opts.unreachable {
                    return Err(DriverError::Unreachable {
                        polls: *failures,
                        last: e,
                        jobs: self.report.jobs.clone(),
                    });
                }
                return Ok(());
            }
        };
        let mut lost = Vec::new();
        for k in self.outstanding() {
            let Slot::Out { job, strikes, .. } = self.slots[k].clone() else {
                continue;
            };
            let state = records
                .iter()
                .find(|r| r.job == job && r.task == k)
                .map(|r| r.state.clone());
            // The output is looked at after the query: a task that ended
            // between the two has written it.
            let why = match &state {
                Some(TaskState::Pending | TaskState::Running) => None,
                Some(TaskState::Failed(word)) => {
                    (!self.look(k)?).then(|| format!("ended {word} without its output"))
                }
                Some(TaskState::Completed) | None => {
                    if self.look(k)? {
                        None
                    } else if strikes + 1 < self.opts.settle {
                        self.slots[k] = Slot::Out {
                            job,
                            state: state.clone(),
                            strikes: strikes + 1,
                        };
                        continue;
                    } else if state.is_some() {
                        Some("completed without writing its output".to_string())
                    } else {
                        Some(match self.sched.ended(job, k) {
                            Some(TaskState::Failed(word)) => {
                                format!("ended {word} without its output")
                            }
                            Some(TaskState::Completed) => {
                                "completed without writing its output".to_string()
                            }
                            _ => "no longer known to the scheduler (cancelled while pending, or forgotten)".to_string(),
                        })
                    }
                }
            };
            match why {
                Some(why) => lost.push((k, why)),
                None => {
                    if let Slot::Out {
                        state: s, strikes, ..
                    } = &mut self.slots[k]
                    {
                        *s = state;
                        *strikes = 0;
                    }
                }
            }
        }
        let mut again = Vec::new();
        for (k, why) in lost {
            let of = self.opts.retries + 1;
            if self.attempts[k] < of {
                (self.on_event)(&Event::Resubmitting {
                    task: k,
                    why: why.clone(),
                    attempt: self.attempts[k] + 1,
                    of,
                });
                self.report.resubmitted.push((k, why));
                again.push(k);
            } else {
                (self.on_event)(&Event::GaveUp {
                    task: k,
                    why: why.clone(),
                });
                self.slots[k] = Slot::GaveUp(why);
            }
        }
        if !again.is_empty() {
            self.submit(again)?;
        }
        Ok(())
    }
}

/// Runs `script` as an array of `tasks` tasks to the end: keeps outputs
/// already there, submits the others, follows them, resubmits failed or
/// lost ones up to `opts.retries` times each. `Ok` once every task's
/// output is there.
pub fn run_array(
    script: &Path,
    tasks: usize,
    sched: &dyn Scheduler,
    clock: &dyn Clock,
    outputs: &dyn Outputs,
    opts: &FollowOptions,
    on_event: &mut dyn FnMut(&Event),
) -> Result<Report, DriverError> {
    let mut d = Driver {
        script,
        sched,
        outputs,
        opts,
        on_event,
        slots: vec![
            Slot::Out {
                job: JobId(0),
                state: None,
                strikes: 0
            };
            tasks
        ],
        attempts: vec![0; tasks],
        report: Report::default(),
    };
    let mut todo = Vec::new();
    for k in 0..tasks {
        match outputs.check(k) {
            Output::Done => {
                d.slots[k] = Slot::Done;
                d.report.kept.push(k);
            }
            Output::Missing => todo.push(k),
            // An exit status left by an earlier job: this one runs it again.
            Output::Exited(status) => {
                outputs
                    .discard(k)
                    .map_err(|source| DriverError::Discard { task: k, source })?;
                (d.on_event)(&Event::Discarded {
                    task: k,
                    why: format!("an earlier job's exit status {status}"),
                });
                todo.push(k);
            }
            Output::Foreign(why) => {
                outputs
                    .discard(k)
                    .map_err(|source| DriverError::Discard { task: k, source })?;
                (d.on_event)(&Event::Discarded { task: k, why });
                todo.push(k);
            }
        }
    }
    if !d.report.kept.is_empty() {
        (d.on_event)(&Event::Kept {
            tasks: d.report.kept.clone(),
        });
    }
    if !todo.is_empty() {
        d.submit(todo)?;
    }
    let (mut failures, mut next_query) = (0, clock.now());
    loop {
        let p = d.progress();
        (d.on_event)(&Event::Progress(p));
        if p.done == p.total {
            return Ok(d.report);
        }
        if p.running + p.pending == 0 {
            let failed = (0..tasks)
                .filter_map(|k| match &d.slots[k] {
                    Slot::GaveUp(why) => Some((k, why.clone())),
                    _ => None,
                })
                .collect();
            return Err(DriverError::Failed {
                failed,
                jobs: d.report.jobs,
            });
        }
        clock.sleep(opts.watch);
        for k in d.outstanding() {
            d.look(k)?;
        }
        if clock.now() >= next_query && !d.outstanding().is_empty() {
            next_query = clock.now() + opts.poll;
            d.query(&mut failures)?;
        }
    }
}

#[cfg(test)]
#[path = "driver_tests.rs"]
mod tests;
