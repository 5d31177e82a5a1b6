//! One twin command as a Slurm job (an array of one task): `twin run` of a
//! scene or a script on a compute node. The task writes the twin's exit
//! status beside its log; the driver follows the job to that file,
//! resubmitting it (a bounded number of times) only when it was lost
//! (cancelled, timed out, its node failed) before writing it. A run that
//! failed (a script that raised, a bad scene) is an answer, not a lost
//! task: it is not run again.

use std::path::PathBuf;

use crate::driver::{
    Clock, DriverError, Event, FollowOptions, Output, Outputs, exit_status, run_array,
};
use crate::scheduler::{JobId, Scheduler};
use crate::script::{Arg, BatchScript, Resources};

/// A twin command to run on Slurm.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommandJob {
    /// The twin binary the task runs (the nodes must see it there).
    pub twin: PathBuf,
    /// Its arguments (`run <scene> --out <out> ...`), paths absolute or
    /// relative to `workdir`.
    pub args: Vec<String>,
    /// The job's name (`squeue`, `sacct`, the log's name).
    pub name: String,
    /// What the job does, one line (the script's first comment).
    pub title: String,
    /// The folder of the sbatch script, the task's log and its exit status.
    pub dir: PathBuf,
    /// Where the task starts (`--chdir`).
    pub workdir: PathBuf,
    pub resources: Resources,
}

/// How a [`CommandJob`] ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finished {
    /// The twin's exit status on the node.
    pub status: i32,
    /// The job that ran it to the end (the last submission).
    pub job: JobId,
    /// Its log (the twin's stdout and stderr).
    pub log: PathBuf,
    /// Every submission, in order (more than one: the task was lost and
    /// resubmitted).
    pub jobs: Vec<JobId>,
}

/// Why a [`CommandJob`] did not come back.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    #[error("cannot write the sbatch script into {}: {source}", dir.display())]
    Script {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot remove the exit status {} an earlier job left: {source}", path.display())]
    Stale {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Driver(#[from] DriverError),
}

impl CommandJob {
    /// The job's sbatch script: one task, its exit status kept.
    #[must_use]
    pub fn script(&self) -> BatchScript {
        BatchScript {
            title: self.title.clone(),
            job_name: self.name.clone(),
            tasks: 1,
            log_dir: self.dir.join("slurm"),
            workdir: self.workdir.clone(),
            resources: self.resources.clone(),
            program: self.twin.clone(),
            args: self.args.iter().map(Arg::text).collect(),
            task_comment: "The twin command; its exit status is written to slurm/exit-K.".into(),
            merge_command: String::new(),
            status_dir: Some(self.dir.join("slurm")),
        }
    }
}

/// The exit status file, as the driver sees it: any status the command
/// ended with by itself is the job's answer (a killed command's is not:
/// the task was lost).
struct Status(PathBuf);

impl Outputs for Status {
    fn check(&self, _task: usize) -> Output {
        match exit_status(&self.0) {
            Some(_) => Output::Done,
            None => Output::Missing,
        }
    }

    fn discard(&self, _task: usize) -> std::io::Result<()> {
        crate::driver::remove_files([Some(self.0.clone())])
    }
}

/// Writes the script, submits the job, follows it to its end (resubmitting
/// it when lost), and returns how the twin exited. An exit status an earlier
/// job left in `dir` is removed first: this job runs in any case.
pub fn run_command(
    job: &CommandJob,
    sched: &dyn Scheduler,
    clock: &dyn Clock,
    opts: &FollowOptions,
    on_event: &mut dyn FnMut(&Event),
) -> Result<Finished, CommandError> {
    let script = job.script();
    let path = script
        .write(&job.dir)
        .map_err(|source| CommandError::Script {
            dir: job.dir.clone(),
            source,
        })?;
    let status_path = script.status_path(0).expect("the script keeps its status");
    crate::driver::remove_files([Some(status_path.clone())]).map_err(|source| {
        CommandError::Stale {
            path: status_path.clone(),
            source,
        }
    })?;
    let report = run_array(
        &path,
        1,
        sched,
        clock,
        &Status(status_path.clone()),
        opts,
        on_event,
    )?;
    let status = exit_status(&status_path).unwrap_or(-1);
    let last = *report.jobs.last().expect("a job was submitted");
    Ok(Finished {
        status,
        job: last,
        log: script.log_path(last, 0),
        jobs: report.jobs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_task_keeps_its_exit_status_and_does_not_exec() {
        let job = CommandJob {
            twin: "/opt/twin".into(),
            args: vec!["run".into(), "my scene.toml".into()],
            name: "twin-run-x".into(),
            title: "twin run of my scene.toml".into(),
            dir: "/d/out".into(),
            workdir: "/d".into(),
            resources: Resources::default(),
        };
        let s = job
            .script()
            .render(std::path::Path::new("/d/out/twin-run-x.sbatch"));
        for line in [
            "rc=0",
            "\"$TWIN\" run 'my scene.toml' || rc=$?",
            "echo \"$rc\" > /d/out/slurm/exit-\"$K\".tmp",
            "mv -f /d/out/slurm/exit-\"$K\".tmp /d/out/slurm/exit-\"$K\"",
            "exit \"$rc\"",
        ] {
            assert!(s.lines().any(|l| l == line), "no line `{line}` in\n{s}");
        }
        assert!(!s.contains("exec "), "{s}");
        assert!(!s.contains("merge"), "a run has nothing to merge:\n{s}");
    }

    /// The script, run by bash as a task would be: the status file holds
    /// the command's exit status, and the task exits with it.
    #[test]
    fn a_failing_command_leaves_its_status() {
        let dir = std::env::temp_dir().join(format!("twin-slurm-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let job = CommandJob {
            twin: "/bin/sh".into(),
            args: vec!["-c".into(), "echo hi; exit 3".into()],
            name: "twin-run-t".into(),
            title: "a test".into(),
            dir: dir.clone(),
            workdir: dir.clone(),
            resources: Resources::default(),
        };
        let path = job.script().write(&dir).unwrap();
        let o = std::process::Command::new("bash")
            .arg(&path)
            .env("SLURM_ARRAY_TASK_ID", "0")
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(3));
        assert_eq!(String::from_utf8_lossy(&o.stdout), "hi\n");
        let status = job.script().status_path(0).unwrap();
        assert_eq!(std::fs::read_to_string(status).unwrap().trim(), "3");
        assert!(Status(job.script().status_path(0).unwrap()).check(0) == Output::Done);
        // A command killed by a signal (cancelled) lost its task.
        std::fs::write(job.script().status_path(0).unwrap(), "143\n").unwrap();
        assert!(Status(job.script().status_path(0).unwrap()).check(0) == Output::Missing);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
