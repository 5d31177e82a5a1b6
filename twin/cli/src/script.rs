//! `twin run <script.py>`, `twin verify <script.py>` and `twin link`: the
//! testbed's Python experiment scripts (its `rps` API) in the twin.

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Args;
use serde::Serialize;
use sha2::{Digest, Sha256};
use twin_core::checks::ApiGeneration;
use twin_core::pipeline::{StepRecord, Twin};
use twin_core::scene::Scene;
use twin_rerun::RunRecorder;
use twin_script::child::{ChildExit, Limits, LogInfo, ScriptJob};
use twin_script::protocol::Figure;
use twin_script::session::{Ending, Observer, PhysicalRobots, SessionOptions, describe};
use twin_script::world::World;

use crate::Failure;
use crate::run::RunArgs;

/// Exit codes of a script run (besides 0, 1 and 2).
pub mod exit {
    /// The script failed: an exception, a non-zero exit, a crash.
    pub const SCRIPT_FAILED: u8 = 3;
    /// The script hit a limit: wall clock, iterations, output, memory, CPU.
    pub const LIMIT: u8 = 4;
    /// The script broke the link's protocol.
    pub const PROTOCOL: u8 = 5;
}

/// Options of script runs.
#[derive(Args, Clone, Debug, Default)]
pub struct ScriptOptions {
    /// Scripts: the number of robots the experiment declares (a script that
    /// creates another number is refused, as the testbed's MismatchingNumbers).
    #[arg(long, value_name = "N")]
    pub robots: Option<usize>,
    /// Scripts: the experiment's declared duration (s); the run stops past
    /// 1.5 x it (the testbed's ExceededDuration). At most 900.
    #[arg(long, value_name = "S", default_value_t = 900.0)]
    pub duration_s: f64,
    /// Scripts: the API generation of the testbed's simulator the script is
    /// written against (default: detected from the names it uses, else v2).
    #[arg(long, value_name = "v1|v2")]
    pub rps_api: Option<ApiGeneration>,
    /// Scripts: a scene whose arena, obstacles, model, noise and safety
    /// settings the script runs in (default: the testbed's arena and the
    /// robot of the API generation, rps barriers).
    #[arg(long = "scene", value_name = "FILE")]
    pub world: Option<PathBuf>,
    /// Scripts: the Python interpreter (default: $TWIN_PYTHON, else the
    /// venv next to the twin binary, else python3).
    #[arg(long, value_name = "PATH")]
    pub python: Option<PathBuf>,
    /// Scripts: an extra file to put next to the script (repeat for more;
    /// files next to the script that it names are copied too).
    #[arg(long = "file", value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Scripts: wall-clock limit of the run (s).
    #[arg(long, value_name = "S", default_value_t = 900)]
    pub max_wall_s: u64,
    /// Scripts: memory limit of the script's process (MiB).
    #[arg(long, value_name = "MIB", default_value_t = 4096)]
    pub memory_mib: u64,
    /// Scripts: step in real time (0.033 s per step), as the testbed does.
    #[arg(long)]
    pub real_time: bool,
}

/// Whether `path` names a Python script (not a scene).
pub fn is_script(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "py")
}

/// Everything about a script run that does not depend on the run's seed.
pub struct Experiment {
    pub script: PathBuf,
    pub name: String,
    pub api: ApiGeneration,
    pub world: World,
    pub files: Vec<PathBuf>,
    /// SHA-256 of the script, its files, its world and API: its certificate.
    pub hash: String,
}

impl Experiment {
    /// Reads the script, its world and its files.
    pub fn load(script: &Path, o: &ScriptOptions) -> Result<Self, Failure> {
        let source = std::fs::read(script).map_err(|e| {
            Failure::input(format!("cannot read the script {}: {e}", script.display()))
        })?;
        let text = String::from_utf8_lossy(&source);
        let api = o
            .rps_api
            .unwrap_or_else(|| twin_script::api::detect(&text).api);
        if !(o.duration_s > 0.0 && o.duration_s <= 900.0) {
            return Err(Failure::input(format!(
                "--duration-s must be in (0, 900] (the testbed's limit), not {}",
                o.duration_s
            )));
        }
        if let Some(n) = o.robots
            && !(1..=twin_script::session::MAX_ROBOTS).contains(&n)
        {
            return Err(Failure::input(format!(
                "--robots must be 1 to {}, not {n}",
                twin_script::session::MAX_ROBOTS
            )));
        }
        let world = match &o.world {
            Some(p) => World::load(p).map_err(Failure::input)?,
            None => World::testbed(api),
        };
        let mut files = o.files.clone();
        for f in &files {
            if !f.is_file() {
                return Err(Failure::input(format!(
                    "--file {}: no such file",
                    f.display()
                )));
            }
        }
        files.extend(named_siblings(script, &text, &files));
        let mut h = Sha256::new();
        h.update(b"twin-script-experiment\0");
        h.update(api.name().as_bytes());
        h.update([0]);
        h.update(&source);
        h.update([0]);
        h.update(world.source.as_bytes());
        let mut sorted = files.clone();
        sorted.sort();
        for f in &sorted {
            h.update([0]);
            h.update(
                f.file_name()
                    .map(|n| n.as_encoded_bytes())
                    .unwrap_or_default(),
            );
            h.update([0]);
            h.update(std::fs::read(f).unwrap_or_default());
        }
        let hash = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        Ok(Self {
            script: script.to_path_buf(),
            name: script
                .file_stem()
                .map_or_else(|| "script".into(), |s| s.to_string_lossy().into_owned()),
            api,
            world,
            files,
            hash,
        })
    }

    /// The job of one run with `seed`.
    pub fn job(
        &self,
        o: &ScriptOptions,
        seed: u64,
        out: Option<&Path>,
    ) -> Result<ScriptJob, Failure> {
        let cache = crate::verify::cache_dir();
        let package_dir = twin_script::package::install(&cache).map_err(|e| {
            Failure::run(format!(
                "cannot write the rps package under {}: {e}",
                cache.display()
            ))
        })?;
        let mut options =
            SessionOptions::new(self.api, self.world.clone(), &self.name, seed, o.duration_s);
        options.declared_robots = o.robots;
        options.wall_clock_limit = Some(Duration::from_secs(o.max_wall_s));
        options.real_time = o.real_time;
        let limits = Limits {
            memory_bytes: Some(o.memory_mib << 20),
            cpu_s: Some(o.max_wall_s + 60),
            ..Limits::default()
        };
        Ok(ScriptJob {
            script: self.script.clone(),
            files: self.files.clone(),
            python: python(o.python.as_deref()),
            package_dir,
            mpl_config_dir: Some(cache.join("matplotlib")),
            options,
            limits,
            log_path: out.map(|d| d.join("log.txt")),
            data_dir: out.map(|d| d.join("data")),
            cpu: twin_script::child::allowed_cpus().first().copied(),
        })
    }
}

/// Files next to the script whose names its source mentions (a logo it
/// loads by relative path), besides those already given.
fn named_siblings(script: &Path, source: &str, given: &[PathBuf]) -> Vec<PathBuf> {
    let dir = script
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.file_name() != script.file_name())
        .filter(|p| p.metadata().is_ok_and(|m| m.len() <= 64 << 20))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                source.contains(&format!("'{n}'")) || source.contains(&format!("\"{n}\""))
            })
        })
        .filter(|p| !given.iter().any(|g| g.file_name() == p.file_name()))
        .collect();
    out.sort();
    out
}

/// The interpreter: `explicit`, else `$TWIN_PYTHON`, else the venv beside
/// the binary (`target/pyenv` for `target/release/twin`), else `python3`.
fn python(explicit: Option<&Path>) -> PathBuf {
    if let Some(p) = explicit {
        return p.to_path_buf();
    }
    if let Some(p) = std::env::var_os("TWIN_PYTHON") {
        return PathBuf::from(p);
    }
    if let Ok(exe) = std::env::current_exe()
        && let Some(target) = exe.parent().and_then(Path::parent)
    {
        let venv = target.join("pyenv/bin/python");
        if venv.is_file() {
            return venv;
        }
    }
    PathBuf::from("python3")
}

/// What `twin run` says about the script, next to the run's summary.
#[derive(Serialize)]
pub struct ScriptReport {
    pub script: PathBuf,
    pub api: ApiGeneration,
    pub world: String,
    pub iterations: u64,
    pub ending: Ending,
    /// The ending in words.
    pub message: String,
    pub exit: ChildExit,
    pub verdict_requested: bool,
    pub refusals: Vec<String>,
    pub log: LogInfo,
    pub data_files: Vec<PathBuf>,
    pub data_skipped: Vec<String>,
    pub figures: u64,
    /// Steps the twin took after the script to brake the robots, and
    /// whether any still moved after them.
    pub stop_steps: u64,
    pub robots_moving: bool,
    pub solves: u64,
    pub solve_time_s: f64,
    pub wall_time_s: f64,
    pub experiment_hash: String,
}

/// `summary.json` of a script run.
#[derive(Serialize)]
struct ScriptSummary<'a> {
    #[serde(flatten)]
    run: Option<&'a twin_core::pipeline::RunSummary>,
    script: &'a ScriptReport,
}

/// Starts the recorders when the twin exists, records every step, keeps
/// the script's last figure.
struct Recording<'a> {
    args: &'a RunArgs,
    out: &'a Path,
    recorder: Option<RunRecorder>,
    files: Vec<PathBuf>,
    figures: u64,
    dt_s: f64,
    /// The run's seed (the scene keeps the world's).
    seed: u64,
    /// The bridge driving the physical robots, once started.
    bridge: Option<hwbridge::BridgeHandle>,
}

impl Observer for Recording<'_> {
    fn started(&mut self, scene: &Scene, twin: &Twin) -> Result<(), String> {
        let (recorder, files) = crate::run::recorder(self.args, scene, twin, self.seed, self.out)
            .map_err(|f| f.message)?;
        self.recorder = Some(recorder);
        self.files = files;
        self.dt_s = scene.dt_s;
        Ok(())
    }

    fn step(&mut self, record: &StepRecord) -> Result<(), String> {
        match &mut self.recorder {
            Some(r) => r.record(record).map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    fn fleet(
        &mut self,
        scene: &Scene,
    ) -> Result<Option<Box<dyn twin_core::pipeline::Fleet>>, String> {
        let Some(path) = &self.args.bridge else {
            return Ok(None);
        };
        let (bridge, handle) = crate::bridge::ready(scene, path).map_err(|f| f.message)?;
        self.bridge = Some(handle);
        Ok(Some(Box::new(bridge)))
    }

    fn figure(&mut self, figure: &Figure) {
        self.figures += 1;
        let _ = std::fs::write(self.out.join("figure.png"), &figure.png);
        if let Some(r) = &mut self.recorder {
            let t = figure.iteration as f64 * self.dt_s;
            if let Err(e) = r.record_figure(t, figure.extent, &figure.png) {
                eprintln!("warning: the script's figure was not logged: {e}");
            }
        }
    }
}

/// `twin run <script.py>`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let o = &args.script;
    let exp = Experiment::load(&args.scene, o)?;
    if !exp.world.scene.safety.enabled {
        crate::verify::bypass_allowed_for(&exp.hash, &exp.script, args.verification.as_deref())?;
    }
    let seed = args.seed.unwrap_or(exp.world.scene.seed);
    let out = crate::run::out_dir(args, &exp.name)?;
    // A previous run's files would be mistaken for this one's.
    for stale in ["summary.json", "log.txt", "run.mcap", "figure.png"] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let _ = std::fs::remove_dir_all(out.join("data"));
    let mut job = exp.job(o, seed, Some(&out))?;
    job.options.cycle = args.cycle;
    if args.bridge.is_some() {
        job.options.physical = match &args.physical {
            Some(ids) => PhysicalRobots::Only(ids.clone()),
            None => PhysicalRobots::All,
        };
    }
    let mut rec = Recording {
        args,
        out: &out,
        recorder: None,
        files: Vec::new(),
        figures: 0,
        dt_s: 0.033,
        seed,
        bridge: None,
    };
    let result = twin_script::child::run(&job, &mut rec).map_err(Failure::run)?;
    let outcome = result.outcome;
    let mut summary = outcome.twin.as_ref().map(Twin::summary);
    if let (Some(s), Some(scene)) = (&mut summary, &outcome.scene) {
        s.verdict = s.checks.verdict(exp.api, scene.dt_s);
    }
    if let (Some(recorder), Some(s)) = (rec.recorder.take(), &summary) {
        recorder.finish(s).map_err(Failure::run)?;
    }
    let report = ScriptReport {
        script: exp.script.clone(),
        api: exp.api,
        world: exp.world.file.display().to_string(),
        iterations: outcome.iterations,
        message: describe(&outcome.ending),
        ending: outcome.ending.clone(),
        exit: result.exit,
        verdict_requested: outcome.verdict_requested,
        refusals: outcome.refusals.clone(),
        log: result.log.clone(),
        data_files: result.data_files.clone(),
        data_skipped: result.data_skipped.clone(),
        figures: rec.figures,
        stop_steps: outcome.stop_steps,
        robots_moving: outcome.twin.as_ref().is_some_and(|t| {
            (0..t.scene().robots.len()).any(|i| {
                let v = t.velocity(i);
                v[0].hypot(v[1]) > 1e-3
            })
        }),
        solves: outcome.solves,
        solve_time_s: outcome.solve_time_s,
        wall_time_s: result.wall_time_s,
        experiment_hash: exp.hash.clone(),
    };
    let json = serde_json::to_string_pretty(&ScriptSummary {
        run: summary.as_ref(),
        script: &report,
    })
    .expect("summaries serialize");
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, &json)
        .map_err(|e| Failure::run(format!("cannot write {}: {e}", summary_path.display())))?;

    let mut files = vec![summary_path];
    if let Some(cycle) = &outcome.cycle {
        let path = out.join("cycle.json");
        std::fs::write(&path, serde_json::to_string_pretty(cycle).expect("json"))
            .map_err(|e| Failure::run(format!("cannot write {}: {e}", path.display())))?;
        files.push(path);
    }
    files.extend(report.log.path.clone());
    files.append(&mut rec.files);
    files.extend(crate::bridge::write_report(rec.bridge.as_ref(), &out)?);
    let video = match (&args.video, &summary) {
        (Some(path), Some(_)) => {
            let log = out.join("run.mcap");
            let job = crate::render::RenderJob::video(path.clone());
            Some(crate::render::render_log(&log, &job)?.text(&log))
        }
        _ => None,
    };
    if args.json {
        println!("{json}");
    } else {
        if let Some(s) = &summary {
            print!("{}", crate::report::text(s));
        }
        print!("{}", text(&report));
        if let (Some(cycle), Some(scene)) = (&outcome.cycle, &outcome.scene) {
            print!("{}", cycle.line(scene.dt_s));
        }
        let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        println!("  files: {}", files.join(", "));
        if let Some(t) = &video {
            print!("{t}");
        }
    }
    verdict_exit(&report)
}

/// The script section of the text summary.
fn text(r: &ScriptReport) -> String {
    let mut o = format!(
        "\n  script {} (rps {}, world {}): {} iterations; {} ({})\n",
        r.script.display(),
        r.api,
        r.world,
        r.iterations,
        r.message,
        r.exit.describe()
    );
    for refusal in &r.refusals {
        o += &format!("  refused: {refusal}\n");
    }
    if let Some(p) = &r.log.path {
        o += &format!(
            "  log: {} ({} bytes{})\n",
            p.display(),
            r.log.bytes,
            if r.log.truncated {
                ", cut at the limit"
            } else {
                ""
            }
        );
    }
    if !r.data_files.is_empty() {
        let names: Vec<String> = r
            .data_files
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        o += &format!("  data files: {}\n", names.join(", "));
    }
    for s in &r.data_skipped {
        o += &format!("  data file left out: {s}\n");
    }
    o
}

/// The exit code a script run deserves.
fn verdict_exit(r: &ScriptReport) -> Result<(), Failure> {
    let code = match &r.ending {
        Ending::Finished { reason, .. } if reason == "exit" && r.exit.code == Some(0) => {
            return Ok(());
        }
        Ending::IterationCap { .. } | Ending::WallClock { .. } | Ending::Stopped { .. } => {
            exit::LIMIT
        }
        Ending::Protocol { .. } => exit::PROTOCOL,
        Ending::Recorder { .. } => 1,
        _ if matches!(r.exit.signal, Some(libc_sig) if libc_sig == 24 || libc_sig == 25) => {
            exit::LIMIT
        }
        _ => exit::SCRIPT_FAILED,
    };
    let tail = r
        .log
        .path
        .as_ref()
        .and_then(|p| std::fs::read_to_string(p).ok())
        .map(|t| {
            let lines: Vec<&str> = t.lines().collect();
            let from = lines.len().saturating_sub(6);
            lines[from..].join("\n    ")
        })
        .filter(|t| !t.is_empty())
        .map(|t| format!("; the log ends with:\n    {t}"))
        .unwrap_or_default();
    Err(Failure {
        code,
        message: format!("{} ({}){tail}", r.message, r.exit.describe()),
    })
}

/// `twin verify <script.py>`.
pub fn verify(args: &crate::verify::VerifyArgs, jobs: usize) -> Result<(), Failure> {
    let exp = Experiment::load(&args.scene, &args.script)?;
    let seed = exp.world.scene.seed;
    let job = exp.job(&args.script, seed, None)?;
    let options = twin_core::verify::VerifyOptions {
        runs: args.runs.max(1),
        jobs,
        barriers: args.barriers,
    };
    let range = match args.shard {
        Some(spec) => twin_core::verify::shard_runs(options.runs, spec.k, spec.n),
        None => 0..options.runs,
    };
    let bar = crate::verify::progress(range.len() as u64);
    let (basis, rows) =
        twin_script::verify::verify_runs(&job, &exp.hash, &options, range, &|done| {
            bar.set_position(done as u64)
        })
        .map_err(|e| Failure {
            code: exit::SCRIPT_FAILED,
            message: format!("verification of {} failed: {e}", exp.script.display()),
        })?;
    bar.finish_and_clear();
    if let Some(spec) = args.shard {
        return crate::verify::write_shard(basis, rows, &options, spec, &exp.name, args);
    }
    let v = twin_core::verify::aggregate_rows(&basis, options.barriers, &rows);
    crate::verify::finish(&v, &exp.script, &exp.name, args)
}

/// `twin link --fd N`: serves one script over an inherited socket (the
/// `rps` package starts it when a script runs outside `twin run`).
#[derive(Args)]
pub struct LinkArgs {
    /// The socket's file descriptor.
    #[arg(long)]
    fd: i32,
    /// The API generation the script runs.
    #[arg(long, default_value = "v2")]
    rps_api: ApiGeneration,
    /// Seed of the run.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Declared duration (s).
    #[arg(long, default_value_t = 900.0)]
    duration_s: f64,
}

pub fn link(args: &LinkArgs) -> Result<(), Failure> {
    use std::os::fd::FromRawFd;
    // SAFETY: the caller passes an open socket it gives to this process.
    let stream = unsafe { std::os::unix::net::UnixStream::from_raw_fd(args.fd) };
    let world = World::testbed(args.rps_api);
    let mut options =
        SessionOptions::new(args.rps_api, world, "script", args.seed, args.duration_s);
    options.wall_clock_limit = None;
    let stop = std::sync::atomic::AtomicBool::new(false);
    let outcome =
        twin_script::session::serve(stream, &options, &mut twin_script::session::Quiet, &stop);
    match outcome.ending {
        Ending::Finished { .. } | Ending::Closed => Ok(()),
        other => Err(Failure::run(describe(&other))),
    }
}
