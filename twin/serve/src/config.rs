//! The service's settings: a TOML file (`twin serve --config FILE`), every
//! key optional, validated once into a frozen [`Config`].

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::ServeError;

/// What the service does and how much it accepts.
#[derive(Debug, Clone)]
pub struct Config {
    /// Where the HTTP server listens (`127.0.0.1:0` picks a free port).
    pub listen: SocketAddr,
    /// The data folder: the database, the blob store, the certificates.
    pub data_dir: PathBuf,
    /// Experiments run at the same time (the run queue's workers).
    pub workers: usize,
    /// Verifications at the same time.
    pub verifiers: usize,
    /// Monte Carlo runs per verification. An experiment that asks to run
    /// without online barriers is verified with at least
    /// [`MIN_RUNS_FOR_BYPASS`] (the twin accepts no bypass with fewer).
    pub verification_runs: usize,
    /// Processes (scripts) or threads (scenes) of one verification.
    pub verification_jobs: usize,
    /// The interpreter of scripts (default: the twin's own choice:
    /// `$TWIN_PYTHON`, the venv beside the binary, `python3`).
    pub python: Option<PathBuf>,
    /// An hwbridge config: scenes with robots of kind `physical` run as
    /// mixed experiments through it. Without one they are refused.
    pub bridge: Option<PathBuf>,
    /// The `twin` binary the workers start (default: this process's).
    pub twin_bin: PathBuf,
    /// Runs an experiment may start before it is failed as interrupted.
    pub max_attempts: u32,
    /// Render `run.mp4` after every run.
    pub video: bool,
    /// Write `run.rrd` with every run.
    pub rrd: bool,
    /// Run experiments as maintenance cycles, as the testbed does (`twin
    /// run --cycle`): the robots leave their charging pads, drive to the
    /// initial conditions, run, and dock again; `result/cycle.json` tells
    /// how each docked.
    pub cycle: bool,
    /// Wall-clock limit of one run or verification process (s).
    pub process_wall_s: u64,
    pub limits: Limits,
    pub testbed: TestbedLimits,
    /// Where verifications and runs execute.
    pub executor: Executor,
}

/// Where the workers' `twin verify` and `twin run` execute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExecutorKind {
    /// As child processes on this machine.
    #[default]
    Local,
    /// As Slurm jobs (`twin verify --slurm`: the runs sharded over a job
    /// array; `twin run --slurm`: one task), followed to their end. The
    /// data folder must be on a file system the nodes share. Mixed
    /// experiments still run here: their robots are this machine's.
    Slurm,
}

/// The executor: `[executor]` in the config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Executor {
    pub kind: ExecutorKind,
    /// `--partition` of the jobs (default: the cluster's default).
    pub partition: Option<String>,
    /// `--time` of one task (default: the partition's).
    pub time: Option<String>,
    /// Shards of a verification, one array task each (default: one per 25
    /// runs).
    pub shards: Option<usize>,
    /// CPUs per task (default: `verification_jobs` for verifications, 1
    /// for runs).
    pub cpus_per_task: Option<usize>,
    /// More sbatch options, as `#SBATCH` lines (`--account=lab`).
    pub sbatch_args: Vec<String>,
    /// Resubmissions of a task that failed or was lost.
    pub retries: u32,
    /// Seconds between two `squeue` queries.
    pub poll_secs: f64,
}

impl Default for Executor {
    fn default() -> Self {
        Self {
            kind: ExecutorKind::Local,
            partition: None,
            time: None,
            shards: None,
            cpus_per_task: None,
            sbatch_args: Vec::new(),
            retries: 3,
            poll_secs: 5.0,
        }
    }
}

impl Executor {
    /// The `--slurm ...` options of a `twin verify` (`verification`) or a
    /// `twin run`; none for the local executor.
    #[must_use]
    pub fn args(&self, verification: bool) -> Vec<String> {
        if self.kind == ExecutorKind::Local {
            return Vec::new();
        }
        let mut a = vec![
            "--slurm".to_string(),
            "--retries".to_string(),
            self.retries.to_string(),
            "--poll-secs".to_string(),
            self.poll_secs.to_string(),
        ];
        let mut opt = |name: &str, v: &Option<String>| {
            if let Some(v) = v {
                a.extend([name.to_string(), v.clone()]);
            }
        };
        opt("--partition", &self.partition);
        opt("--time", &self.time);
        opt(
            "--cpus-per-task",
            &self.cpus_per_task.map(|c| c.to_string()),
        );
        if verification {
            opt("--shards", &self.shards.map(|c| c.to_string()));
        }
        a.extend(self.sbatch_args.iter().map(|s| format!("--sbatch-arg={s}")));
        a
    }
}

/// The twin refuses to bypass the barriers on a verification of fewer runs
/// (the testbed's policy).
pub const MIN_RUNS_FOR_BYPASS: usize = 50;

/// What one user may upload and how often.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// A whole submission request (bytes).
    pub max_request_bytes: u64,
    /// One uploaded file, or one file unpacked from a bundle (bytes).
    pub max_file_bytes: u64,
    /// Extra files of one experiment (uploaded and unpacked together).
    pub max_files: usize,
    /// Everything a bundle (zip) unpacks to (bytes).
    pub max_bundle_bytes: u64,
    /// Submissions a user may make per minute, on average.
    pub submissions_per_minute: f64,
    /// Submissions a user may make at once before the rate applies.
    pub submission_burst: u32,
    /// Experiments a user may have waiting, verifying or running.
    pub max_active_per_user: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_request_bytes: 256 << 20,
            max_file_bytes: 64 << 20,
            max_files: 32,
            max_bundle_bytes: 256 << 20,
            submissions_per_minute: 6.0,
            submission_burst: 10,
            max_active_per_user: 20,
        }
    }
}

/// The testbed's rules for an experiment (its user guide and its
/// server-side verifier's configuration).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TestbedLimits {
    pub max_robots: usize,
    pub max_duration_s: f64,
    /// Steps with a robot outside the boundaries, per run on average,
    /// above which the experiment is rejected (`RobotsOutsideBoundaries`).
    pub max_outside_boundaries_steps: f64,
    /// Robots-too-close counts per run on average above which the
    /// experiment is rejected (`RobotsTooClose`).
    pub max_too_close_steps: f64,
}

impl Default for TestbedLimits {
    fn default() -> Self {
        Self {
            max_robots: twin_script::session::MAX_ROBOTS,
            max_duration_s: 900.0,
            max_outside_boundaries_steps: 100.0,
            max_too_close_steps: 100.0,
        }
    }
}

/// The file's shape: every key optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    listen: Option<String>,
    data_dir: Option<PathBuf>,
    workers: Option<usize>,
    verifiers: Option<usize>,
    verification_runs: Option<usize>,
    verification_jobs: Option<usize>,
    python: Option<PathBuf>,
    bridge: Option<PathBuf>,
    twin_bin: Option<PathBuf>,
    max_attempts: Option<u32>,
    video: Option<bool>,
    rrd: Option<bool>,
    cycle: Option<bool>,
    process_wall_s: Option<u64>,
    #[serde(default)]
    limits: Limits,
    #[serde(default)]
    testbed: TestbedLimits,
    #[serde(default)]
    executor: Executor,
}

/// Command-line values that win over the file's.
#[derive(Debug, Default, Clone)]
pub struct Overrides {
    pub listen: Option<String>,
    pub data_dir: Option<PathBuf>,
    pub workers: Option<usize>,
}

impl Config {
    /// The settings of `file` (none: every default), with `overrides`.
    /// Relative paths in the file are relative to its folder; those on the
    /// command line to the current one.
    pub fn load(file: Option<&Path>, overrides: &Overrides) -> Result<Self, ServeError> {
        let (raw, base) = match file {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    ServeError::Config(format!("cannot read {}: {e}", path.display()))
                })?;
                let raw: RawConfig = toml::from_str(&text)
                    .map_err(|e| ServeError::Config(format!("{}: {e}", path.display())))?;
                let base = path
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
                (raw, base)
            }
            None => (RawConfig::default(), PathBuf::from(".")),
        };
        let rel = |p: PathBuf| if p.is_absolute() { p } else { base.join(p) };
        let listen_text = overrides
            .listen
            .clone()
            .or(raw.listen)
            .unwrap_or_else(|| "127.0.0.1:8080".into());
        let listen: SocketAddr = listen_text.parse().map_err(|e| {
            ServeError::Config(format!("listen: {listen_text:?} is no address:port ({e})"))
        })?;
        let data_dir = overrides
            .data_dir
            .clone()
            .or_else(|| raw.data_dir.map(rel))
            .unwrap_or_else(|| PathBuf::from("twin-serve-data"));
        let twin_bin = match raw.twin_bin.map(rel) {
            Some(p) => p,
            None => std::env::current_exe().map_err(|e| {
                ServeError::Config(format!("cannot find the twin binary itself: {e}"))
            })?,
        };
        let config = Self {
            listen,
            data_dir,
            workers: overrides.workers.or(raw.workers).unwrap_or(1),
            verifiers: raw.verifiers.unwrap_or(1),
            verification_runs: raw.verification_runs.unwrap_or(MIN_RUNS_FOR_BYPASS),
            verification_jobs: raw.verification_jobs.unwrap_or(1),
            python: raw.python.map(rel),
            bridge: raw.bridge.map(rel),
            twin_bin,
            max_attempts: raw.max_attempts.unwrap_or(3),
            video: raw.video.unwrap_or(true),
            rrd: raw.rrd.unwrap_or(true),
            cycle: raw.cycle.unwrap_or(false),
            process_wall_s: raw.process_wall_s.unwrap_or(3600),
            limits: raw.limits,
            testbed: raw.testbed,
            executor: raw.executor,
        };
        config.validate()?;
        Ok(config)
    }

    fn validate(&self) -> Result<(), ServeError> {
        let bad = |m: &str| Err(ServeError::Config(m.to_string()));
        if self.workers == 0 || self.verifiers == 0 {
            return bad("workers and verifiers must be at least 1");
        }
        if self.verification_runs == 0 || self.verification_jobs == 0 {
            return bad("verification_runs and verification_jobs must be at least 1");
        }
        if self.max_attempts == 0 {
            return bad("max_attempts must be at least 1");
        }
        let l = &self.limits;
        if l.submissions_per_minute <= 0.0 || l.submission_burst == 0 {
            return bad(
                "limits.submissions_per_minute and limits.submission_burst must be positive",
            );
        }
        if l.max_file_bytes == 0 || l.max_request_bytes < l.max_file_bytes {
            return bad("limits.max_request_bytes must be at least limits.max_file_bytes (> 0)");
        }
        let x = &self.executor;
        if !(x.poll_secs > 0.0 && x.poll_secs.is_finite())
            || x.shards == Some(0)
            || x.cpus_per_task == Some(0)
        {
            return bad(
                "executor.poll_secs, executor.shards and executor.cpus_per_task must be positive",
            );
        }
        let t = &self.testbed;
        if !(1..=twin_script::session::MAX_ROBOTS).contains(&t.max_robots) {
            return bad("testbed.max_robots must be 1 to 50 (the twin's limit)");
        }
        if !(t.max_duration_s > 0.0 && t.max_duration_s <= 900.0) {
            return bad("testbed.max_duration_s must be in (0, 900] (the twin's limit)");
        }
        Ok(())
    }

    /// Verification runs of an experiment (at least [`MIN_RUNS_FOR_BYPASS`]
    /// when it asks to run without barriers).
    #[must_use]
    pub fn runs_for(&self, barriers: bool) -> usize {
        if barriers {
            self.verification_runs
        } else {
            self.verification_runs.max(MIN_RUNS_FOR_BYPASS)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_text(text: &str) -> Result<Config, ServeError> {
        let dir = std::env::temp_dir().join(format!("twin-serve-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("serve.toml");
        std::fs::write(&path, text).unwrap();
        Config::load(Some(&path), &Overrides::default())
    }

    #[test]
    fn defaults_and_relative_paths() {
        let c = from_text("data_dir = \"data\"\nworkers = 2\n[limits]\nmax_files = 3\n").unwrap();
        assert!(c.data_dir.ends_with("data") && c.data_dir.is_absolute());
        assert_eq!((c.workers, c.verifiers, c.limits.max_files), (2, 1, 3));
        assert_eq!(c.verification_runs, 50);
        assert_eq!(c.runs_for(false), 50);
    }

    #[test]
    fn few_runs_still_fifty_for_a_bypass() {
        let c = from_text("verification_runs = 2\n").unwrap();
        assert_eq!((c.runs_for(true), c.runs_for(false)), (2, 50));
    }

    #[test]
    fn the_slurm_executor_adds_its_options() {
        let c = from_text("").unwrap();
        assert_eq!(c.executor.kind, ExecutorKind::Local);
        assert!(c.executor.args(true).is_empty());
        let c = from_text(
            "[executor]\nkind = \"slurm\"\npartition = \"short\"\nshards = 4\npoll_secs = 0.5\nsbatch_args = [\"--account=lab\"]\n",
        )
        .unwrap();
        let a = c.executor.args(true).join(" ");
        assert_eq!(
            a,
            "--slurm --retries 3 --poll-secs 0.5 --partition short --shards 4 --sbatch-arg=--account=lab"
        );
        assert!(!c.executor.args(false).contains(&"--shards".to_string()));
        let e = from_text("[executor]\nkind = \"cloud\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cloud") && e.contains("kind"), "{e}");
    }

    #[test]
    fn errors_name_the_key() {
        let e = from_text("workerz = 2\n").unwrap_err().to_string();
        assert!(e.contains("workerz"), "{e}");
        let e = from_text("listen = \"nowhere\"\n").unwrap_err().to_string();
        assert!(e.contains("listen"), "{e}");
        let e = from_text("[testbed]\nmax_robots = 51\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("max_robots"), "{e}");
    }
}
