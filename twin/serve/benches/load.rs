//! Load on loopback: the real `twin serve` (this profile's `twin` binary,
//! built if missing), 200 submissions of a small scene from 20 concurrent
//! clients (one user each), every client then polling its experiments
//! until all are final. Prints the API's latency while the workers are
//! busy (every request is made while experiments wait or run) and the
//! pipeline's throughput.
//!
//! `cargo bench -p twin-serve --bench load [-- SUBMISSIONS CLIENTS WORKERS]`

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use twin_serve::client::{LoadOptions, Op, Part, ServerProcess, add_user, load, twin_bin_beside};

fn twin_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("bench executable");
    let bin = twin_bin_beside(&exe);
    if !bin.exists() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let ok = Command::new(env!("CARGO"))
            .current_dir(root)
            .args(["build", "--release", "-q", "-p", "twin"])
            .status()
            .expect("cargo build")
            .success();
        assert!(ok, "cargo build -p twin failed");
    }
    bin
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let submissions = args.first().copied().unwrap_or(200);
    let clients = args.get(1).copied().unwrap_or(20);
    let workers = args.get(2).copied().unwrap_or(2);
    let dir = std::env::temp_dir().join(format!("twin-serve-load-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("serve.toml");
    std::fs::write(
        &config,
        format!(
            "listen = \"127.0.0.1:0\"\ndata_dir = \"data\"\nworkers = {workers}\nverifiers = {workers}\n\
             verification_runs = 1\nvideo = false\nrrd = false\n\
             [limits]\nsubmission_burst = 1000\nsubmissions_per_minute = 60000\n"
        ),
    )
    .unwrap();
    let bin = twin_bin();
    let tokens: Vec<String> = (0..clients)
        .map(|i| add_user(&bin, &config, &format!("client{i}"), false).unwrap())
        .collect();
    let server = ServerProcess::start(&bin, &config, &[]).unwrap();
    let scene = "name = \"load\"\nduration_s = 0.5\nseed = 1\n[[robots]]\nid = 0\npose = [0.0, 0.0, 0.0]\n\
                 [controller.go_to_pose]\ngoals = [[0.1, 0.0, 0.0]]\n";
    let options = LoadOptions {
        submissions,
        clients,
        parts: vec![Part::file("scene", "load.toml", scene.as_bytes().to_vec())],
        poll_interval: Duration::from_millis(200),
        timeout: Duration::from_secs(3600),
    };
    let r = load(&server.url, &tokens, &options);
    let done = r.states.values().filter(|s| *s == "done").count();
    let unique: std::collections::BTreeSet<&String> = r.ids.iter().collect();
    println!(
        "twin serve load: {submissions} submissions from {clients} clients, {workers} workers + {workers} verifiers, loopback\n"
    );
    println!(
        "  {:<22} {:>8} {:>10} {:>10} {:>10} {:>10}",
        "request", "count", "p50 ms", "p95 ms", "p99 ms", "max ms"
    );
    let ms = |d: Option<Duration>| d.map_or(f64::NAN, |d| d.as_secs_f64() * 1e3);
    for (name, op) in [
        ("POST /api/experiments", Some(Op::Submit)),
        ("GET /api/experiments/ID", Some(Op::Get)),
        ("GET /api/experiments", Some(Op::List)),
        ("all", None),
    ] {
        println!(
            "  {:<22} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1}",
            name,
            r.count(op),
            ms(r.quantile(op, 0.5)),
            ms(r.quantile(op, 0.95)),
            ms(r.quantile(op, 0.99)),
            ms(r.quantile(op, 1.0)),
        );
    }
    println!(
        "\n  submitted {} (unique {}), done {done}, other final {}, errors {}",
        r.ids.len(),
        unique.len(),
        r.states.len() - done,
        r.errors.len()
    );
    println!(
        "  wall {:.1} s: {:.2} experiments/s through verification and run",
        r.wall.as_secs_f64(),
        r.ids.len() as f64 / r.wall.as_secs_f64()
    );
    for e in r.errors.iter().take(5) {
        println!("  error: {e}");
    }
    drop(server);
    let _ = std::fs::remove_dir_all(&dir);
}
