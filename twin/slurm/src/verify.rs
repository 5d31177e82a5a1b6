//! A twin verification as a Slurm job array: task `K` runs `twin verify
//! <input> --runs R --shard K/N --out <out>`, the driver follows the array,
//! and the shards are merged into the verification one machine makes.

use std::path::PathBuf;

use twin_core::verify::Verification;
use twin_core::verify::shard::{ShardError, ShardFile, ShardIdentity, ShardSpec, merge};

use crate::driver::{
    Clock, DriverError, Event, FollowOptions, Output, Outputs, Report, exit_status, run_array,
};
use crate::scheduler::{JobId, Scheduler, SchedulerError};
use crate::script::{Arg, BatchScript, Resources, shell_quote};

/// A verification to make on Slurm.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyJob {
    /// The twin binary the tasks run (the nodes must see it there).
    pub twin: PathBuf,
    /// The scene (`.toml`) or experiment script (`.py`), absolute.
    pub input: PathBuf,
    /// The experiment's name (the job's name is `twin-verify-<name>`).
    pub name: String,
    pub runs: usize,
    /// Shards, one array task each (at most `runs`).
    pub shards: usize,
    pub barriers: bool,
    /// More `twin verify` arguments every task gets (a script's options:
    /// `--robots`, `--scene`, ...), absolute paths.
    pub args: Vec<String>,
    /// What the shards must be for (content hash and seed); `None` takes
    /// any shards that agree with each other.
    pub expect: Option<(String, u64)>,
    /// The output folder (absolute): shards, the sbatch script, the tasks'
    /// logs, `verification.json`.
    pub out: PathBuf,
    /// Where tasks start (`--chdir`).
    pub workdir: PathBuf,
    pub resources: Resources,
}

/// Why a verification on Slurm did not come back.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    #[error("cannot write the sbatch script into {}: {source}", dir.display())]
    Script {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Driver(#[from] DriverError),
    #[error("the shards do not merge: {0}")]
    Merge(#[from] ShardError),
    #[error(
        "the merged verification is for content {found}, not {expected} (the input was edited)"
    )]
    Edited { found: String, expected: String },
}

impl VerifyJob {
    /// Shard `k`'s file.
    #[must_use]
    pub fn shard_path(&self, k: usize) -> PathBuf {
        self.out
            .join(ShardFile::name(ShardSpec { k, n: self.shards }))
    }

    /// `twin verify merge <out> --out <out>`: what merges the shards once
    /// every task has written its own.
    #[must_use]
    pub fn merge_command(&self) -> String {
        let out = shell_quote(&self.out.display().to_string());
        format!(
            "{} verify merge {out} --out {out}",
            shell_quote(&self.twin.display().to_string())
        )
    }

    /// The array's sbatch script.
    #[must_use]
    pub fn script(&self) -> BatchScript {
        let mut args = vec![
            Arg::text("verify"),
            Arg::path(&self.input),
            Arg::text("--runs"),
            Arg::text(self.runs.to_string()),
            Arg::text("--shard"),
            Arg::Shard,
            Arg::text("--jobs"),
            Arg::Cpus,
            Arg::text("--out"),
            Arg::path(&self.out),
        ];
        if self.barriers {
            args.push(Arg::text("--barriers"));
        }
        args.extend(self.args.iter().map(Arg::text));
        BatchScript {
            title: format!(
                "twin verify of {}: {} runs in {} shards, barriers {}",
                self.input.display(),
                self.runs,
                self.shards,
                if self.barriers { "on" } else { "off" }
            ),
            job_name: format!("twin-verify-{}", self.name),
            tasks: self.shards,
            log_dir: self.out.join("slurm"),
            workdir: self.workdir.clone(),
            resources: self.resources.clone(),
            program: self.twin.clone(),
            args,
            task_comment: format!(
                "Shard K of N: the runs K*{r}/N .. (K+1)*{r}/N of the verification, with the\n\
                 seeds one machine gives them, on as many threads as the task has CPUs,\n\
                 written to {}/shard-K-of-N.json.",
                self.out.display(),
                r = self.runs
            ),
            merge_command: self.merge_command(),
            status_dir: Some(self.out.join("slurm")),
        }
    }

    fn identity(&self) -> Option<ShardIdentity> {
        self.expect.as_ref().map(|(hash, seed)| ShardIdentity {
            content_hash: hash.clone(),
            seed: *seed,
            runs: self.runs,
            shards: self.shards,
            barriers: self.barriers,
        })
    }

    /// Writes the sbatch script (and the log folder) into the output
    /// folder; returns its path.
    pub fn write_script(&self) -> Result<PathBuf, VerifyError> {
        self.script()
            .write(&self.out)
            .map_err(|source| VerifyError::Script {
                dir: self.out.clone(),
                source,
            })
    }
}

/// The shard files of a [`VerifyJob`], as the driver sees them.
struct Shards<'a> {
    job: &'a VerifyJob,
    want: Option<ShardIdentity>,
}

impl Outputs for Shards<'_> {
    fn check(&self, k: usize) -> Output {
        let path = self.job.shard_path(k);
        if !path.exists() {
            // Without its shard, the task may have said why it failed.
            let status = self
                .job
                .script()
                .status_path(k)
                .and_then(|p| exit_status(&p));
            return match status {
                Some(s) if s != 0 => Output::Exited(s),
                _ => Output::Missing,
            };
        }
        let shard = match ShardFile::read(&path) {
            Ok(s) => s,
            // Shards appear whole (renamed into place): a file that does
            // not read is no shard of ours; the task rewrites it.
            Err(_) => return Output::Missing,
        };
        let want = self.want.clone().unwrap_or_else(|| ShardIdentity {
            content_hash: shard.basis.content_hash.clone(),
            seed: shard.basis.seed,
            runs: self.job.runs,
            shards: self.job.shards,
            barriers: self.job.barriers,
        });
        match shard.check(&path, k, &want) {
            Ok(()) => Output::Done,
            Err(e) => Output::Foreign(e.to_string()),
        }
    }

    fn discard(&self, k: usize) -> std::io::Result<()> {
        crate::driver::remove_files([
            Some(self.job.shard_path(k)),
            self.job.script().status_path(k),
        ])
    }
}

/// Writes the script and submits every shard, without following them
/// (`--no-wait`): the job id and the script's path.
pub fn submit(job: &VerifyJob, sched: &dyn Scheduler) -> Result<(JobId, PathBuf), VerifyError> {
    let script = job.write_script()?;
    let tasks: Vec<usize> = (0..job.shards).collect();
    let id = sched
        .submit(&script, &tasks)
        .map_err(|e: SchedulerError| VerifyError::Driver(DriverError::Submit(e)))?;
    Ok((id, script))
}

/// Makes the verification on Slurm: writes the script, runs the array to
/// the end (shards already in the output folder for this exact
/// verification are kept), merges the shards. The result is the
/// verification `twin verify` makes on one machine, bit for bit.
pub fn verify(
    job: &VerifyJob,
    sched: &dyn Scheduler,
    clock: &dyn Clock,
    opts: &FollowOptions,
    on_event: &mut dyn FnMut(&Event),
) -> Result<(Verification, Report), VerifyError> {
    let script = job.write_script()?;
    let shards = Shards {
        job,
        want: job.identity(),
    };
    let report = run_array(&script, job.shards, sched, clock, &shards, opts, on_event)?;
    let files: Vec<PathBuf> = (0..job.shards).map(|k| job.shard_path(k)).collect();
    let v = merge(&files)?;
    if let Some((hash, _)) = &job.expect
        && &v.scene_hash != hash
    {
        return Err(VerifyError::Edited {
            found: v.scene_hash,
            expected: hash.clone(),
        });
    }
    Ok((v, report))
}

/// The number of shards of `runs` runs when none is asked for: one per 25
/// runs, at most 1000 (Slurm's default `MaxArraySize` is 1001).
#[must_use]
pub fn default_shards(runs: usize) -> usize {
    runs.div_ceil(25).clamp(1, 1000)
}
