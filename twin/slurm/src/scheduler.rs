//! The scheduler seen by the driver: submit an array, list its tasks, ask
//! how a forgotten task ended, cancel. [`Slurm`] does it with Slurm's own
//! commands (`sbatch`, `squeue`, `sacct`, `scancel`); tests use a mock.

use std::fmt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};

/// A Slurm job id (an array's, `%A` / `%F`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JobId(pub u64);

impl fmt::Display for JobId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// Where one array task is, as the scheduler says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TaskState {
    /// Waiting for resources (or held).
    Pending,
    /// Started and not over: running, configuring, completing, suspended,
    /// requeued.
    Running,
    /// Ended with exit code 0.
    Completed,
    /// Ended otherwise; the scheduler's word for it (`FAILED`,
    /// `CANCELLED`, `TIMEOUT`, `NODE_FAIL`, `OUT_OF_MEMORY`, `PREEMPTED`,
    /// `BOOT_FAIL`, `DEADLINE`, ...).
    Failed(String),
}

impl TaskState {
    /// The state of a Slurm state word (`squeue %T`, `sacct State`; a
    /// trailing `by <uid>` is dropped).
    #[must_use]
    pub fn parse(word: &str) -> Self {
        let word = word
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_end_matches('+');
        match word {
            "PENDING" | "PD" => Self::Pending,
            "RUNNING" | "R" | "CONFIGURING" | "CF" | "COMPLETING" | "CG" | "SUSPENDED" | "S"
            | "REQUEUED" | "RQ" | "REQUEUE_FED" | "REQUEUE_HOLD" | "RESIZING" | "SIGNALING"
            | "STAGE_OUT" | "STOPPED" | "ST" | "RESV_DEL_HOLD" => Self::Running,
            "COMPLETED" | "CD" => Self::Completed,
            other => Self::Failed(other.to_string()),
        }
    }
}

/// One array task the scheduler knows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskRecord {
    pub job: JobId,
    /// The task's index in the array (`%a`, `$SLURM_ARRAY_TASK_ID`).
    pub task: usize,
    pub state: TaskState,
}

/// A scheduler command that failed.
#[derive(Debug, thiserror::Error)]
pub enum SchedulerError {
    #[error("cannot run `{program}` (is Slurm installed and on PATH?): {source}")]
    Spawn {
        program: String,
        source: std::io::Error,
    },
    #[error("`{command}` failed ({status}): {stderr}")]
    Command {
        command: String,
        status: String,
        stderr: String,
    },
    #[error("unexpected output of `{command}`: {output}")]
    Output { command: String, output: String },
}

/// What the driver needs of a batch scheduler.
pub trait Scheduler {
    /// Submits `script` as an array of the tasks `tasks` (sorted, not
    /// empty); returns the array's job id.
    fn submit(&self, script: &Path, tasks: &[usize]) -> Result<JobId, SchedulerError>;

    /// The tasks of `jobs` the scheduler knows: waiting and running ones,
    /// and ended ones while it remembers them. A task it no longer lists
    /// is absent, not an error.
    fn tasks(&self, jobs: &[JobId]) -> Result<Vec<TaskRecord>, SchedulerError>;

    /// How a task the scheduler no longer lists ended, from its accounting
    /// if it keeps one; `None` when it cannot tell.
    fn ended(&self, _job: JobId, _task: usize) -> Option<TaskState> {
        None
    }

    /// Cancels whatever is left of `jobs`.
    fn cancel(&self, jobs: &[JobId]) -> Result<(), SchedulerError>;
}

/// `--array` of `tasks` (sorted): runs of consecutive indices as ranges,
/// `0-3,5,7-8`.
#[must_use]
pub fn array_spec(tasks: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < tasks.len() {
        let start = tasks[i];
        let mut end = start;
        while i + 1 < tasks.len() && tasks[i + 1] == end + 1 {
            i += 1;
            end = tasks[i];
        }
        parts.push(if end == start {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    parts.join(",")
}

/// The job id `sbatch --parsable` prints: `123` or `123;cluster`.
pub fn parse_job_id(stdout: &str) -> Option<JobId> {
    let line = stdout.lines().map(str::trim).find(|l| !l.is_empty())?;
    line.split(';').next()?.trim().parse().ok().map(JobId)
}

/// Task records from `squeue --array --format=%F|%K|%T` lines, keeping
/// those of `jobs`. Lines that are not array tasks (`%K` is `N/A`) or that
/// do not parse are skipped.
#[must_use]
pub fn parse_squeue(stdout: &str, jobs: &[JobId]) -> Vec<TaskRecord> {
    stdout
        .lines()
        .filter_map(|line| {
            let mut f = line.trim().split('|');
            let job = JobId(f.next()?.trim().parse().ok()?);
            let task = f.next()?.trim().parse().ok()?;
            let state = TaskState::parse(f.next()?.trim());
            jobs.contains(&job)
                .then_some(TaskRecord { job, task, state })
        })
        .collect()
}

/// The state of task `task` of `job` in `sacct --parsable2 --format=JobID,State`
/// lines (`123_4|CANCELLED by 0`).
#[must_use]
pub fn parse_sacct(stdout: &str, job: JobId, task: usize) -> Option<TaskState> {
    let want = format!("{job}_{task}");
    stdout.lines().find_map(|line| {
        let (id, state) = line.trim().split_once('|')?;
        (id == want).then(|| TaskState::parse(state))
    })
}

/// Slurm, through its commands (found on `PATH`, or in `bin_dir`). They
/// read the cluster from the environment as usual (`SLURM_CONF`, ...).
#[derive(Debug, Default)]
pub struct Slurm {
    /// Where `sbatch`, `squeue`, `sacct` and `scancel` are (default: `PATH`).
    pub bin_dir: Option<PathBuf>,
    /// Set once `sacct` has said there is no accounting (no `slurmdbd`):
    /// it is not asked again.
    no_accounting: AtomicBool,
}

impl Slurm {
    /// Slurm's commands on `PATH`.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    fn run(&self, program: &str, args: &[String]) -> Result<String, SchedulerError> {
        let exe = self
            .bin_dir
            .as_ref()
            .map_or_else(|| PathBuf::from(program), |d| d.join(program));
        let command = format!("{program} {}", args.join(" "));
        let out =
            Command::new(&exe)
                .args(args)
                .output()
                .map_err(|source| SchedulerError::Spawn {
                    program: exe.display().to_string(),
                    source,
                })?;
        if !out.status.success() {
            return Err(SchedulerError::Command {
                command,
                status: out.status.to_string(),
                stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
            });
        }
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    }
}

impl Scheduler for Slurm {
    fn submit(&self, script: &Path, tasks: &[usize]) -> Result<JobId, SchedulerError> {
        let args = vec![
            "--parsable".to_string(),
            format!("--array={}", array_spec(tasks)),
            script.display().to_string(),
        ];
        let out = self.run("sbatch", &args)?;
        parse_job_id(&out).ok_or_else(|| SchedulerError::Output {
            command: format!("sbatch {}", args.join(" ")),
            output: out.trim().to_string(),
        })
    }

    fn tasks(&self, jobs: &[JobId]) -> Result<Vec<TaskRecord>, SchedulerError> {
        // The user's jobs, filtered here: `squeue --jobs` fails outright
        // when the only job named is no longer known.
        let args = [
            "--noheader",
            "--array",
            "--me",
            "--states=all",
            "--format=%F|%K|%T",
        ]
        .map(String::from);
        Ok(parse_squeue(&self.run("squeue", &args)?, jobs))
    }

    fn ended(&self, job: JobId, task: usize) -> Option<TaskState> {
        if self.no_accounting.load(Ordering::Relaxed) {
            return None;
        }
        let args = [
            "--noheader",
            "--parsable2",
            "--allocations",
            &format!("--jobs={job}_{task}"),
            "--format=JobID,State",
        ]
        .map(String::from);
        match self.run("sacct", &args) {
            Ok(out) => parse_sacct(&out, job, task),
            Err(_) => {
                // Without slurmdbd: "Slurm accounting storage is disabled".
                self.no_accounting.store(true, Ordering::Relaxed);
                None
            }
        }
    }

    fn cancel(&self, jobs: &[JobId]) -> Result<(), SchedulerError> {
        if jobs.is_empty() {
            return Ok(());
        }
        let args: Vec<String> = jobs.iter().map(ToString::to_string).collect();
        self.run("scancel", &args).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_group_consecutive_tasks() {
        assert_eq!(array_spec(&[0, 1, 2, 3, 5, 7, 8]), "0-3,5,7-8");
        assert_eq!(array_spec(&[4]), "4");
        assert_eq!(array_spec(&[0, 2, 4]), "0,2,4");
    }

    #[test]
    fn sbatch_squeue_and_sacct_output_parse() {
        assert_eq!(parse_job_id("1234\n"), Some(JobId(1234)));
        assert_eq!(parse_job_id("77;cluster2\n"), Some(JobId(77)));
        assert_eq!(parse_job_id("Submitted batch job 5"), None);
        let squeue = "12|3|PENDING\n12|0|RUNNING\n12|1|COMPLETED\n12|2|CANCELLED\n9|0|RUNNING\n13|N/A|RUNNING\n";
        let tasks = parse_squeue(squeue, &[JobId(12), JobId(13)]);
        assert_eq!(tasks.len(), 4);
        assert_eq!(tasks[0].state, TaskState::Pending);
        assert_eq!(tasks[1].state, TaskState::Running);
        assert_eq!(tasks[2].state, TaskState::Completed);
        assert_eq!(tasks[3].state, TaskState::Failed("CANCELLED".into()));
        let sacct = "12_0|COMPLETED\n12_4|CANCELLED by 0\n";
        assert_eq!(
            parse_sacct(sacct, JobId(12), 4),
            Some(TaskState::Failed("CANCELLED".into()))
        );
        assert_eq!(parse_sacct(sacct, JobId(12), 5), None);
        assert_eq!(TaskState::parse("COMPLETING"), TaskState::Running);
        assert_eq!(
            TaskState::parse("OUT_OF_MEMORY"),
            TaskState::Failed("OUT_OF_MEMORY".into())
        );
    }
}
