//! `twin verify ... --slurm` and `twin sweep ... --slurm`: the shards as a
//! Slurm job array (twin-slurm writes the sbatch script, submits it,
//! follows it, resubmits failed or lost tasks), then the merge one machine
//! would have written.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use twin_slurm::{
    Arg, BatchScript, CommandJob, Event, FollowOptions, JobId, Output, Outputs, Resources,
    Scheduler as _, Slurm, SystemClock, VerifyJob,
};

use crate::Failure;

/// The Slurm options of `twin verify` and `twin sweep`.
#[derive(Args, Debug, Clone)]
pub struct SlurmOptions {
    /// Run the shards as a Slurm job array (sbatch), follow it, resubmit
    /// failed or lost tasks, then merge. The sbatch script is kept in the
    /// output folder.
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: the partition (default: the cluster's default).
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// With --slurm: shards, one array task each (default: one per 25 runs
    /// for a verification, one per point for a sweep).
    #[arg(long, requires = "slurm")]
    pub shards: Option<usize>,
    /// With --slurm: wall-clock limit of one task (sbatch --time, e.g.
    /// 00:30:00).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// With --slurm: CPUs per task (default: --jobs, else 1).
    #[arg(long, requires = "slurm")]
    pub cpus_per_task: Option<usize>,
    /// With --slurm: more sbatch options, one per use (`--sbatch-arg=--account=lab`).
    #[arg(long = "sbatch-arg", requires = "slurm", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// With --slurm: resubmissions a failed or lost task may have.
    #[arg(long, default_value_t = 3, requires = "slurm")]
    pub retries: u32,
    /// With --slurm: seconds between two squeue queries.
    #[arg(long, default_value_t = 10.0, requires = "slurm")]
    pub poll_secs: f64,
    /// With --slurm: submit, print the job id and the merge command, and
    /// return (no following, no resubmission).
    #[arg(long, requires = "slurm")]
    pub no_wait: bool,
}

impl SlurmOptions {
    fn resources(&self, jobs: Option<usize>) -> Resources {
        Resources {
            partition: self.partition.clone(),
            time: self.time.clone(),
            cpus_per_task: self.cpus_per_task.or(jobs).unwrap_or(1).max(1),
            sbatch_args: self.sbatch_args.clone(),
        }
    }

    fn follow(&self) -> FollowOptions {
        FollowOptions {
            poll: Duration::from_secs_f64(self.poll_secs.max(0.1)),
            watch: Duration::from_secs_f64(self.poll_secs.clamp(0.1, 1.0)),
            retries: self.retries,
            ..FollowOptions::default()
        }
    }
}

/// Options of the command line a task must not get again (the driver sets
/// them, or they are the driver's own): name and whether a value follows.
const DRIVER_OPTIONS: &[(&str, bool)] = &[
    ("--slurm", false),
    ("--partition", true),
    ("--shards", true),
    ("--time", true),
    ("--cpus-per-task", true),
    ("--sbatch-arg", true),
    ("--retries", true),
    ("--poll-secs", true),
    ("--no-wait", false),
    ("--runs", true),
    ("--jobs", true),
    ("--out", true),
    ("--shard", true),
    ("--json", false),
];

/// The arguments after `twin <command> <input>` that every task gets as
/// they are (a script's options, `--set`, `--barriers`, `--run`): the
/// command line less the driver's options. Paths among them must be
/// absolute or relative to the folder the twin started in (tasks start
/// there too).
fn passed_args(input: &Path) -> Vec<String> {
    let all: Vec<String> = std::env::args().skip(2).collect();
    let mut out = Vec::new();
    let mut i = 0;
    let mut input_seen = false;
    while i < all.len() {
        let a = &all[i];
        i += 1;
        if !input_seen && !a.starts_with('-') && Path::new(a) == input {
            input_seen = true;
            continue;
        }
        let name = a.split('=').next().unwrap_or(a);
        if let Some(&(_, value)) = DRIVER_OPTIONS.iter().find(|(n, _)| *n == name) {
            if value && !a.contains('=') {
                i += 1;
            }
            continue;
        }
        out.push(a.clone());
    }
    out
}

fn absolute(p: &Path) -> Result<PathBuf, Failure> {
    std::path::absolute(p).map_err(|e| Failure::input(format!("{}: {e}", p.display())))
}

fn twin_exe() -> Result<PathBuf, Failure> {
    std::env::current_exe().map_err(|e| Failure::run(format!("cannot find the twin binary: {e}")))
}

/// The jobs this process submitted: when it is told to stop (SIGTERM, as
/// `twin serve` stops a worker, or Ctrl-C), they are cancelled before it
/// exits, so nothing keeps running on the cluster for nobody.
fn cancel_on_stop() -> Result<Arc<Mutex<Vec<JobId>>>, Failure> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let jobs: Arc<Mutex<Vec<JobId>>> = Arc::default();
    let mut signals = signal_hook::iterator::Signals::new([SIGTERM, SIGINT, SIGHUP])
        .map_err(|e| Failure::run(format!("cannot watch for signals: {e}")))?;
    let watched = Arc::clone(&jobs);
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let jobs = watched.lock().map(|j| j.clone()).unwrap_or_default();
            if !jobs.is_empty() {
                let list: Vec<String> = jobs.iter().map(ToString::to_string).collect();
                eprintln!(
                    "twin: stopped (signal {sig}): cancelling Slurm job(s) {}",
                    list.join(", ")
                );
                if let Err(e) = Slurm::new().cancel(&jobs) {
                    eprintln!("twin: scancel failed: {e}");
                }
            }
            std::process::exit(128 + sig);
        }
    });
    Ok(jobs)
}

/// [`reporter`], and each submitted job noted in `jobs` (for
/// [`cancel_on_stop`]).
fn reporter_noting(total: usize, jobs: Arc<Mutex<Vec<JobId>>>) -> impl FnMut(&Event) {
    let mut report = reporter(total);
    move |e: &Event| {
        if let Event::Submitted { job, .. } = e
            && let Ok(mut j) = jobs.lock()
        {
            j.push(*job);
        }
        report(e);
    }
}

/// Prints the driver's events: a progress bar on a terminal, lines else.
fn reporter(total: usize) -> impl FnMut(&Event) {
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(total as u64);
        b.set_style(
            ProgressStyle::with_template("{spinner} slurm {bar:40} {pos}/{len} tasks  {msg}")
                .expect("template"),
        );
        Some(b)
    } else {
        None
    };
    let mut last = None;
    move |e: &Event| {
        let line = match e {
            Event::Progress(p) => {
                if let Some(b) = &bar {
                    b.set_position(p.done as u64);
                    b.set_message(format!(
                        "{} running, {} pending, {} resubmitted",
                        p.running, p.pending, p.resubmitted
                    ));
                    if p.done == p.total {
                        b.finish_and_clear();
                    }
                    return;
                }
                if last == Some(*p) {
                    return;
                }
                last = Some(*p);
                format!(
                    "slurm: {}/{} tasks done, {} running, {} pending, {} resubmitted",
                    p.done, p.total, p.running, p.pending, p.resubmitted
                )
            }
            Event::Submitted { job, tasks } => {
                format!(
                    "slurm: submitted job {job}, array {}",
                    twin_slurm::scheduler::array_spec(tasks)
                )
            }
            Event::Kept { tasks } => format!(
                "slurm: kept the outputs of tasks {} already there",
                twin_slurm::scheduler::array_spec(tasks)
            ),
            Event::Discarded { task, why } => {
                format!("slurm: removed a stale output of task {task}: {why}")
            }
            Event::Resubmitting {
                task,
                why,
                attempt,
                of,
            } => format!("slurm: task {task} {why}; resubmitting (attempt {attempt} of {of})"),
            Event::GaveUp { task, why } => format!("slurm: task {task} {why}; giving up"),
            Event::Unreachable { error } => format!("slurm: squeue failed ({error}); retrying"),
            Event::Done { .. } => return,
        };
        match &bar {
            Some(b) => b.println(line),
            None => eprintln!("{line}"),
        }
    }
}

/// `twin verify <input> --slurm ...`.
pub fn verify(args: &crate::verify::VerifyArgs, o: &SlurmOptions) -> Result<(), Failure> {
    let input = absolute(&args.scene)?;
    let runs = args.runs.max(1);
    // A scene's identity is known before the run: shards of another
    // content found in the folder are replaced; a script's comes from its
    // shards (they must agree with each other).
    let (name, expect) = if crate::script::is_script(&input) {
        let stem = input.file_stem().map_or_else(
            || "script".to_string(),
            |s| s.to_string_lossy().into_owned(),
        );
        (stem, None)
    } else {
        let scene = twin_core::scene::Scene::load(&input).map_err(Failure::input)?;
        (scene.name.clone(), Some((scene.content_hash(), scene.seed)))
    };
    let out = absolute(
        &args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("recordings").join(&name)),
    )?;
    let job = VerifyJob {
        twin: twin_exe()?,
        input: input.clone(),
        name: name.clone(),
        runs,
        shards: o
            .shards
            .unwrap_or_else(|| twin_slurm::default_shards(runs))
            .clamp(1, runs),
        barriers: args.barriers,
        args: passed_args(&args.scene)
            .into_iter()
            .filter(|a| a != "--barriers")
            .collect(),
        expect,
        out: out.clone(),
        workdir: absolute(Path::new("."))?,
        resources: o.resources(args.jobs),
    };
    let slurm = Slurm::new();
    if o.no_wait {
        let (id, script) =
            twin_slurm::submit(&job, &slurm).map_err(|e| Failure::run(e.to_string()))?;
        println!(
            "twin verify: submitted job {id} ({} tasks, script {})\n  follow: squeue --job {id}\n  merge when done: {}",
            job.shards,
            script.display(),
            job.merge_command()
        );
        return Ok(());
    }
    let jobs = cancel_on_stop()?;
    let (v, _report) = twin_slurm::verify(
        &job,
        &slurm,
        &SystemClock::default(),
        &o.follow(),
        &mut reporter_noting(job.shards, jobs),
    )
    .map_err(|e| match e {
        twin_slurm::VerifyError::Driver(d) => driver_failure(d, &job.script()),
        e => Failure::run(e.to_string()),
    })?;
    crate::verify::finish_to(&v, &args.scene, &out, args.json)
}

/// A sweep's shard files, as the driver sees them.
struct SweepShards<'a> {
    out: &'a Path,
    shards: usize,
    want: crate::sweep::SweepIdentity,
    script: &'a BatchScript,
}

impl SweepShards<'_> {
    fn path(&self, k: usize) -> PathBuf {
        self.out
            .join(format!("sweep-shard-{k}-of-{}.json", self.shards))
    }
}

impl Outputs for SweepShards<'_> {
    fn check(&self, k: usize) -> Output {
        let Ok(text) = std::fs::read_to_string(self.path(k)) else {
            // Without its shard, the task may have said why it failed.
            let status = self
                .script
                .status_path(k)
                .and_then(|p| twin_slurm::exit_status(&p));
            return match status {
                Some(s) if s != 0 => Output::Exited(s),
                _ => Output::Missing,
            };
        };
        let Ok(s) = serde_json::from_str::<crate::sweep::SweepShard>(&text) else {
            return Output::Missing;
        };
        match self.want.differs(&s, k, self.shards) {
            None => Output::Done,
            Some(why) => Output::Foreign(why),
        }
    }

    fn discard(&self, k: usize) -> std::io::Result<()> {
        twin_slurm::driver::remove_files([Some(self.path(k)), self.script.status_path(k)])
    }
}

/// `twin sweep <scene> --slurm ...`.
pub fn sweep(
    args: &crate::sweep::SweepArgs,
    o: &SlurmOptions,
    want: crate::sweep::SweepIdentity,
    name: &str,
) -> Result<(), Failure> {
    let input = absolute(&args.scene)?;
    let out = absolute(
        &args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("recordings").join(format!("{name}-sweep"))),
    )?;
    let shards = o.shards.unwrap_or(want.points).clamp(1, want.points.max(1));
    let twin = twin_exe()?;
    let q = |p: &Path| twin_slurm::script::shell_quote(&p.display().to_string());
    let merge_command = format!("{} sweep merge {} --out {}", q(&twin), q(&out), q(&out));
    let mut task_args = vec![
        Arg::text("sweep"),
        Arg::path(&input),
        Arg::text("--runs"),
        Arg::text(want.runs.to_string()),
        Arg::text("--shard"),
        Arg::Shard,
        Arg::text("--jobs"),
        Arg::Cpus,
        Arg::text("--out"),
        Arg::path(&out),
    ];
    task_args.extend(passed_args(&args.scene).into_iter().map(Arg::Text));
    let script = BatchScript {
        title: format!(
            "twin sweep of {}: {} points in {shards} shards",
            input.display(),
            want.points
        ),
        job_name: format!("twin-sweep-{name}"),
        tasks: shards,
        log_dir: out.join("slurm"),
        workdir: absolute(Path::new("."))?,
        resources: o.resources(args.jobs),
        program: twin,
        args: task_args,
        task_comment: format!(
            "Shard K of N: the grid points K*P/N .. (K+1)*P/N (P = {}), written to\n{}/sweep-shard-K-of-N.json.",
            want.points,
            out.display()
        ),
        merge_command: merge_command.clone(),
        status_dir: Some(out.join("slurm")),
    };
    let path = script.write(&out).map_err(|e| {
        Failure::run(format!(
            "cannot write the sbatch script into {}: {e}",
            out.display()
        ))
    })?;
    let slurm = Slurm::new();
    if o.no_wait {
        let tasks: Vec<usize> = (0..shards).collect();
        let id = slurm
            .submit(&path, &tasks)
            .map_err(|e| Failure::run(e.to_string()))?;
        println!(
            "twin sweep: submitted job {id} ({shards} tasks, script {})\n  follow: squeue --job {id}\n  merge when done: {merge_command}",
            path.display()
        );
        return Ok(());
    }
    let outputs = SweepShards {
        out: &out,
        shards,
        want,
        script: &script,
    };
    let jobs = cancel_on_stop()?;
    twin_slurm::run_array(
        &path,
        shards,
        &slurm,
        &SystemClock::default(),
        &outputs,
        &o.follow(),
        &mut reporter_noting(shards, jobs),
    )
    .map_err(|e| driver_failure(e, &script))?;
    crate::sweep::merge_and_write(std::slice::from_ref(&out), &out)
}

/// `twin run <scene|script> --slurm ...`: the run as a Slurm job of one
/// task, followed to its end (resubmitted if lost before it ended); this
/// process then ends as the run did on its node (the same exit status, its
/// output, `--json`'s summary). The run's files are written by the node
/// into `--out` (a shared file system).
pub fn run(args: &crate::run::RunArgs, o: &SlurmOptions) -> Result<(), Failure> {
    if o.shards.is_some() {
        return Err(Failure::input(
            "--shards splits a verification or a sweep; a run is one task",
        ));
    }
    if args.bridge.is_some() {
        return Err(Failure::input(
            "--bridge drives physical robots from this machine; a mixed run cannot go to Slurm (drop --slurm)",
        ));
    }
    if args.spawn || args.connect.is_some() {
        return Err(Failure::input(
            "--spawn and --connect stream to a viewer here; with --slurm save the recording (--rrd FILE) instead",
        ));
    }
    let input = absolute(&args.scene)?;
    let name = if crate::script::is_script(&input) {
        input.file_stem().map_or_else(
            || "script".to_string(),
            |s| s.to_string_lossy().into_owned(),
        )
    } else {
        twin_core::scene::Scene::load(&input)
            .map_err(Failure::input)?
            .name
    };
    let out = absolute(
        &args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("recordings").join(&name)),
    )?;
    let mut task_args = vec![
        "run".to_string(),
        input.display().to_string(),
        "--out".to_string(),
        out.display().to_string(),
    ];
    task_args.extend(passed_args(&args.scene));
    let job = CommandJob {
        twin: twin_exe()?,
        args: task_args,
        name: format!("twin-run-{name}"),
        title: format!("twin run of {}, into {}", input.display(), out.display()),
        dir: out.clone(),
        workdir: absolute(Path::new("."))?,
        resources: o.resources(None),
    };
    let slurm = Slurm::new();
    if o.no_wait {
        let script = job.script();
        let path = script.write(&out).map_err(|e| {
            Failure::run(format!(
                "cannot write the sbatch script into {}: {e}",
                out.display()
            ))
        })?;
        let id = slurm
            .submit(&path, &[0])
            .map_err(|e| Failure::run(e.to_string()))?;
        println!(
            "twin run: submitted job {id} (script {})\n  follow: squeue --job {id}\n  the run writes into {}; its exit status: {}",
            path.display(),
            out.display(),
            script
                .status_path(0)
                .expect("a run keeps its status")
                .display()
        );
        return Ok(());
    }
    let jobs = cancel_on_stop()?;
    let done = twin_slurm::run_command(
        &job,
        &slurm,
        &SystemClock::default(),
        &o.follow(),
        &mut reporter_noting(1, jobs),
    )
    .map_err(|e| Failure::run(e.to_string()))?;
    if done.status != 0 {
        return Err(task_failure(done.job, done.status, &done.log));
    }
    let log = std::fs::read_to_string(&done.log).unwrap_or_default();
    if args.json {
        let path = out.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Failure::run(format!(
                "the run ended but {} cannot be read: {e}",
                path.display()
            ))
        })?;
        println!("{}", text.trim_end());
        eprint!("{log}");
    } else {
        print!("{log}");
    }
    Ok(())
}

/// How a task's own failure ends this process: its log on stderr, then its
/// exit status, with its own error as the message (what `twin` would have
/// said here; `twin serve` reads it as it reads a local run's).
fn task_failure(job: JobId, status: i32, log_path: &Path) -> Failure {
    let log = std::fs::read_to_string(log_path).unwrap_or_default();
    eprint!("{log}");
    let said = twin_serve::process::error_text(log_path);
    Failure {
        code: u8::try_from(status).unwrap_or(1),
        message: format!(
            "{said} (on Slurm: job {job}, exit status {status}, log {})",
            log_path.display()
        ),
    }
}

/// A driver's error as this process's failure: a task whose command
/// failed ends it as that command ended ([`task_failure`]).
fn driver_failure(e: twin_slurm::DriverError, script: &BatchScript) -> Failure {
    match e {
        twin_slurm::DriverError::Exited { task, job, status } => {
            task_failure(job, status, &script.log_path(job, task))
        }
        e => Failure::run(e.to_string()),
    }
}
