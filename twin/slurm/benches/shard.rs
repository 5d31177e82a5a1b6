//! Sharding plus merge against one machine: a verification of 1000 runs of a
//! small scene (3 robots, 4 s), made whole, then as N shards (each shard's
//! runs, its file written) and merged. The shards run one after another on
//! the same threads, so the difference is what sharding itself costs (the
//! split, the files, the merge), not what a cluster's scheduler adds.
//!
//! `cargo bench -p twin-slurm --bench shard` (`TWIN_BENCH_RUNS`, `TWIN_BENCH_JOBS`
//! to change the size).

use std::path::PathBuf;
use std::time::Instant;

use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;
use twin_core::verify::shard::{ShardFile, ShardSpec, merge};
use twin_core::verify::{Basis, VerifyOptions, shard_runs, verify, verify_runs};

const SCENE: &str = r#"name = "bench3"
duration_s = 4.0
seed = 5
[safety]
enabled = false
[[robots]]
id = 0
pose = [-0.6, 0.0, 0.0]
[[robots]]
id = 1
pose = [0.6, 0.1, 3.14159]
[[robots]]
id = 2
pose = [0.0, -0.5, 1.5708]
[controller.go_to]
goals = [[0.6, 0.0], [-0.6, 0.1], [0.0, 0.5]]
max_speed_mps = 0.15
"#;

/// CPU time of this process (user + system), seconds: the machine may be
/// shared, so the overhead is reported in CPU time as well as wall time.
fn cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn env(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let runs = env("TWIN_BENCH_RUNS", 1000);
    let jobs = env("TWIN_BENCH_JOBS", 1);
    let scene = Scene::parse(SCENE, "bench3.toml").expect("the bench scene parses");
    let registry = ControllerRegistry::builtin();
    let options = VerifyOptions {
        runs,
        jobs,
        barriers: false,
    };
    let reps = env("TWIN_BENCH_REPS", 5);
    let counts = [8usize, 40, 100];
    // Interleaved repetitions, the lowest of each kept: the machine may be
    // shared, and the lowest is the least disturbed.
    let mut single = Timing::worst();
    let mut sharded = vec![Timing::worst(); counts.len()];
    for _ in 0..reps {
        let (t, c) = (Instant::now(), cpu_s());
        let whole = verify(&scene, &registry, &options, &|_| {}).expect("verify");
        single.keep(Timing {
            runs_s: t.elapsed().as_secs_f64(),
            files_s: 0.0,
            merge_s: 0.0,
            cpu_s: cpu_s() - c,
        });
        let whole_json = serde_json::to_string(&whole).unwrap();
        for (i, &n) in counts.iter().enumerate() {
            let (timing, merged) = shards_and_merge(&scene, &registry, &options, n);
            assert_eq!(
                serde_json::to_string(&merged).unwrap(),
                whole_json,
                "the merge differs from one machine's verification"
            );
            sharded[i].keep(timing);
        }
    }

    println!("{runs} runs of a 3-robot, 4 s scene, {jobs} thread(s), lowest of {reps}");
    println!(
        "{:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "", "runs (s)", "files (s)", "merge (s)", "wall (s)", "overhead", "CPU (s)", "overhead"
    );
    println!(
        "{:<18} {:>9.3} {:>9} {:>9} {:>9.3} {:>9} {:>9.3} {:>9}",
        "one machine",
        single.runs_s,
        "-",
        "-",
        single.wall_s(),
        "-",
        single.cpu_s,
        "-"
    );
    for (t, n) in sharded.iter().zip(counts) {
        println!(
            "{:<18} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>7.1} % {:>9.3} {:>7.1} %",
            format!("{n} shards + merge"),
            t.runs_s,
            t.files_s,
            t.merge_s,
            t.wall_s(),
            100.0 * (t.wall_s() / single.wall_s() - 1.0),
            t.cpu_s,
            100.0 * (t.cpu_s / single.cpu_s - 1.0)
        );
    }
    println!(
        "cost per run: {:.2} ms of CPU ({:.2} ms wall on {jobs} thread(s))",
        1e3 * single.cpu_s / runs as f64,
        1e3 * single.wall_s() * jobs as f64 / runs as f64
    );
}

/// One measurement: seconds making runs, writing shard files, merging, and
/// the process's CPU seconds for all of it.
#[derive(Debug, Clone, Copy)]
struct Timing {
    runs_s: f64,
    files_s: f64,
    merge_s: f64,
    cpu_s: f64,
}

impl Timing {
    fn worst() -> Self {
        Self {
            runs_s: f64::INFINITY,
            files_s: f64::INFINITY,
            merge_s: f64::INFINITY,
            cpu_s: f64::INFINITY,
        }
    }
    fn wall_s(&self) -> f64 {
        self.runs_s + self.files_s + self.merge_s
    }
    /// Keeps the lower of each figure.
    fn keep(&mut self, t: Self) {
        self.runs_s = self.runs_s.min(t.runs_s);
        self.files_s = self.files_s.min(t.files_s);
        self.merge_s = self.merge_s.min(t.merge_s);
        self.cpu_s = self.cpu_s.min(t.cpu_s);
    }
}

/// The verification as `n` shards, one after another, each written to a
/// file, then merged from the files.
fn shards_and_merge(
    scene: &Scene,
    registry: &ControllerRegistry,
    options: &VerifyOptions,
    n: usize,
) -> (Timing, twin_core::verify::Verification) {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("twin-bench-shard-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let basis = Basis::of(scene);
    let (mut runs_s, mut files_s) = (0.0, 0.0);
    let c = cpu_s();
    for k in 0..n {
        let t = Instant::now();
        let rows = verify_runs(
            scene,
            registry,
            options,
            shard_runs(options.runs, k, n),
            &|_| {},
        )
        .expect("shard");
        runs_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        ShardFile::new(basis.clone(), rows, options.runs, ShardSpec { k, n }, false)
            .write(&dir)
            .expect("write shard");
        files_s += t.elapsed().as_secs_f64();
    }
    let t = Instant::now();
    let merged = merge(std::slice::from_ref(&dir)).expect("merge");
    let merge_s = t.elapsed().as_secs_f64();
    let cpu = cpu_s() - c;
    let _ = std::fs::remove_dir_all(&dir);
    (
        Timing {
            runs_s,
            files_s,
            merge_s,
            cpu_s: cpu,
        },
        merged,
    )
}
