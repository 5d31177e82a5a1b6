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
    let (t, c) = (Instant::now(), cpu_s());
    let whole = verify(&scene, &registry, &options, &|_| {}).expect("verify");
    let (single_s, single_cpu_s) = (t.elapsed().as_secs_f64(), cpu_s() - c);
    let whole_json = serde_json::to_string(&whole).unwrap();

    println!("{runs} runs of a 3-robot, 4 s scene, {jobs} thread(s)");
    println!(
        "{:<18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "", "runs (s)", "files (s)", "merge (s)", "wall (s)", "overhead", "CPU (s)", "overhead"
    );
    println!(
        "{:<18} {:>9.3} {:>9} {:>9} {:>9.3} {:>9} {:>9.3} {:>9}",
        "one machine", single_s, "-", "-", single_s, "-", single_cpu_s, "-"
    );
    for n in [8usize, 40, 100] {
        let dir: PathBuf =
            std::env::temp_dir().join(format!("twin-bench-shard-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut basis_scene = scene.clone();
        basis_scene.safety.enabled = false;
        let (mut runs_s, mut files_s) = (0.0, 0.0);
        let c = cpu_s();
        for k in 0..n {
            let t = Instant::now();
            let rows = verify_runs(&scene, &registry, &options, shard_runs(runs, k, n), &|_| {})
                .expect("shard");
            runs_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            ShardFile::new(
                Basis::of(&basis_scene),
                rows,
                runs,
                ShardSpec { k, n },
                false,
            )
            .write(&dir)
            .expect("write shard");
            files_s += t.elapsed().as_secs_f64();
        }
        let t = Instant::now();
        let merged = merge(std::slice::from_ref(&dir)).expect("merge");
        let merge_s = t.elapsed().as_secs_f64();
        let sharded_cpu_s = cpu_s() - c;
        assert_eq!(
            serde_json::to_string(&merged).unwrap(),
            whole_json,
            "the merge differs from one machine's verification"
        );
        let total = runs_s + files_s + merge_s;
        println!(
            "{:<18} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>7.1} % {:>9.3} {:>7.1} %",
            format!("{n} shards + merge"),
            runs_s,
            files_s,
            merge_s,
            total,
            100.0 * (total / single_s - 1.0),
            sharded_cpu_s,
            100.0 * (sharded_cpu_s / single_cpu_s - 1.0)
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    println!(
        "cost per run: {:.2} ms of CPU ({:.2} ms wall on {jobs} thread(s))",
        1e3 * single_cpu_s / runs as f64,
        1e3 * single_s * jobs as f64 / runs as f64
    );
}
