//! What the script link costs per step, next to the pipeline step without
//! it, and the 3000-iteration, 10-robot barrier example end to end.
//!
//! `cargo bench -p twin-script --bench link` (the Python rows need the venv
//! with the testbed's library set: `$TWIN_PYTHON`, else `target/pyenv`).
//!
//! Rows, for N = 10 and 50 robots standing still in a grid (barriers on):
//! - `pipeline`: `Twin::step_with` alone, the baseline;
//! - `link (Rust client)`: a Rust script over the socket (the link's
//!   framing and the two wake-ups, without Python);
//! - `link (Python rps)`: a real `rps` script in its own process, timed
//!   inside the script (`get_poses`, `set_velocities`, `step`); V2 at
//!   N = 10, v1 at N = 50 (V2 places robots from 22 charger slots).
//!
//! The link's overhead is each row minus the pipeline's.

use std::io::Write;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use twin_core::checks::ApiGeneration;
use twin_core::control::Commands;
use twin_core::pipeline::{StepOptions, Twin};
use twin_script::child::{Limits, ScriptJob, allowed_cpus, run};
use twin_script::client::{Client, Reply};
use twin_script::protocol::{FromChild, Init, Step};
use twin_script::session::{Quiet, SessionOptions, serve};
use twin_script::world::World;

const STEPS: u64 = 3000;

fn grid(n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            [
                -1.35 + 0.3 * (i % 10) as f64,
                -0.75 + 0.3 * (i / 10) as f64,
                0.0,
            ]
        })
        .collect()
}

fn options(n: usize) -> SessionOptions {
    options_for(ApiGeneration::V2, n)
}

fn options_for(api: ApiGeneration, n: usize) -> SessionOptions {
    let mut o = SessionOptions::new(api, World::testbed(api), "bench", 1, 900.0);
    o.declared_robots = Some(n);
    o.wall_clock_limit = None;
    o
}

fn init(poses: &[[f64; 3]]) -> Init {
    Init {
        number_of_robots: poses.len() as i64,
        poses: poses.to_vec(),
        initial_conditions: poses.to_vec(),
        initialize: false,
        use_distance_sensors: false,
        obstacles: Vec::new(),
        show_figure: false,
        sim_in_real_time: false,
    }
}

/// The pipeline alone: microseconds per step.
fn pipeline(n: usize) -> f64 {
    let o = options(n);
    let scene = o.world.compose("bench", 900.0, &init(&grid(n))).unwrap();
    let mut twin = Twin::with_controller(&scene, Box::new(Still), 1).unwrap();
    let t0 = Instant::now();
    for _ in 0..STEPS {
        let _ = twin.observe();
        twin.step_with(
            Commands::unicycle(vec![[0.0; 2]; n]),
            StepOptions::default(),
        );
    }
    t0.elapsed().as_secs_f64() / STEPS as f64 * 1e6
}

struct Still;
impl twin_core::control::Controller for Still {
    fn command(&mut self, _: &twin_core::control::Observation<'_>) -> Commands {
        Commands::unicycle(Vec::new())
    }
}

fn pin(cpu: usize) {
    // SAFETY: sets this thread's affinity to one CPU.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

/// A Rust client over the link: microseconds per step.
fn rust_link(n: usize) -> f64 {
    let cpu = allowed_cpus().first().copied().unwrap_or(0);
    let (twin_end, script_end) = UnixStream::pair().unwrap();
    let o = options(n);
    std::thread::scope(|s| {
        let h = s.spawn(move || {
            pin(cpu);
            let mut c = Client::new(script_end);
            c.hello("v2").unwrap();
            c.call(&FromChild::Init(Box::new(init(&grid(n))))).unwrap();
            c.recv().unwrap();
            let cmds = vec![[0.0; 2]; n];
            let t0 = Instant::now();
            for k in 1..=STEPS {
                let r = c
                    .call(&FromChild::Step(Step {
                        iteration: k,
                        initializing: false,
                        commands: cmds.clone(),
                    }))
                    .unwrap();
                assert!(matches!(r, Reply::Obs(_)));
            }
            let per = t0.elapsed().as_secs_f64() / STEPS as f64 * 1e6;
            c.bye(false).unwrap();
            per
        });
        pin(cpu);
        let stop = AtomicBool::new(false);
        serve(twin_end, &o, &mut Quiet, &stop);
        h.join().unwrap()
    })
}

fn python() -> Option<PathBuf> {
    let p = std::env::var_os("TWIN_PYTHON")
        .map(PathBuf::from)
        .or_else(|| {
            let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
            Some(root.join("target/pyenv/bin/python"))
        })?;
    p.is_file().then_some(p)
}

fn job(script: &Path, python: &Path, dir: &Path, n: Option<usize>) -> ScriptJob {
    job_for(ApiGeneration::V2, script, python, dir, n)
}

fn job_for(
    api: ApiGeneration,
    script: &Path,
    python: &Path,
    dir: &Path,
    n: Option<usize>,
) -> ScriptJob {
    let package_dir = twin_script::package::install(&dir.join("cache")).unwrap();
    let mut o = options_for(api, n.unwrap_or(10));
    o.declared_robots = n;
    ScriptJob {
        script: script.to_path_buf(),
        files: Vec::new(),
        python: python.to_path_buf(),
        package_dir,
        mpl_config_dir: Some(dir.join("mpl")),
        options: o,
        limits: Limits::default(),
        log_path: Some(dir.join("log.txt")),
        data_dir: None,
        cpu: allowed_cpus().first().copied(),
    }
}

/// A Python `rps` script: microseconds per iteration, timed in the script.
/// V2 places its robots from 22 charger slots, so above 22 robots the
/// script is a v1 one (as a researcher with 50 robots writes it).
fn python_link(n: usize, python: &Path, dir: &Path) -> f64 {
    let script = dir.join(format!("steps_{n}.py"));
    let mut f = std::fs::File::create(&script).unwrap();
    let v1 = n > 22;
    let create = if v1 {
        "r = robotarium.Robotarium(N, False, False, x0)"
    } else {
        "r = robotarium.Robotarium(number_of_robots=N, show_figure=False, initial_conditions=x0, skip_initialization=True, sim_in_real_time=False)"
    };
    let end = if v1 { "r.call_at_scripts_end()\n" } else { "" };
    write!(
        f,
        "import time\nimport numpy as np\nimport rps.robotarium as robotarium\n\
         N = {n}\nx0 = np.array({poses:?}).T\n\
         {create}\n\
         ids = np.arange(N)\nzero = np.zeros((2, N))\n\
         t0 = time.perf_counter()\n\
         for k in range({STEPS}):\n    x = r.get_poses()\n    r.set_velocities(ids, zero)\n    r.step()\n\
         print('us per step', (time.perf_counter() - t0) / {STEPS} * 1e6)\n{end}",
        poses = grid(n).iter().map(|p| p.to_vec()).collect::<Vec<_>>()
    )
    .unwrap();
    drop(f);
    let api = if v1 {
        ApiGeneration::V1
    } else {
        ApiGeneration::V2
    };
    let out = run(&job_for(api, &script, python, dir, Some(n)), &mut Quiet).unwrap();
    assert!(out.outcome.ending.is_normal(), "{:?}", out.outcome.ending);
    let log = std::fs::read_to_string(dir.join("log.txt")).unwrap();
    log.lines()
        .find_map(|l| l.strip_prefix("us per step "))
        .and_then(|v| v.trim().parse().ok())
        .expect("the script prints its time")
}

fn main() {
    let dir = std::env::temp_dir().join(format!("twin-link-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let py = python();
    println!(
        "script link, {STEPS} steps, robots standing still in a grid, barriers on (us per step)\n"
    );
    println!(
        "| robots | pipeline (baseline) | link, Rust client | overhead | link, Python rps | overhead |"
    );
    println!("|---|---|---|---|---|---|");
    for n in [10, 50] {
        let base = pipeline(n);
        let rust = rust_link(n);
        let (pyv, pyo) = match &py {
            Some(p) => {
                let v = python_link(n, p, &dir);
                (format!("{v:.1}"), format!("{:.1}", v - base))
            }
            None => ("-".into(), "-".into()),
        };
        println!(
            "| {n} | {base:.1} | {rust:.1} | {:.1} | {pyv} | {pyo} |",
            rust - base
        );
    }
    match &py {
        None => println!("\n(no Python with numpy: set TWIN_PYTHON for the Python rows)"),
        Some(p) => {
            let example =
                Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/examples/v2_si_barriers.py");
            let t0 = Instant::now();
            let out = run(&job(&example, p, &dir, Some(10)), &mut Quiet).unwrap();
            let wall = t0.elapsed();
            assert!(out.outcome.ending.is_normal(), "{:?}", out.outcome.ending);
            println!(
                "\nv2_si_barriers.py (10 robots, drive-in + 3000 iterations, barrier certificate every step): {} iterations in {:.2} s wall end to end ({:.0} us per iteration)",
                out.outcome.iterations,
                wall.as_secs_f64(),
                wall.as_secs_f64() / out.outcome.iterations as f64 * 1e6
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    std::thread::sleep(Duration::from_millis(10));
}
