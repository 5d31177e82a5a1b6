//! Monte Carlo verification time: 50 runs of a 10-robot, 60-second scene,
//! on one worker (the baseline) and on every core.
//!
//! `cargo bench -p twin-core --bench verify`

use std::f64::consts::FRAC_PI_2;
use std::time::Instant;

use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;
use twin_core::verify::{VerifyOptions, verify};

/// Ten robots on two rows swap rows, crossing in the middle.
fn scene() -> String {
    let mut robots = String::new();
    let mut goals = Vec::new();
    for i in 0..10 {
        let x = -1.2 + 0.6 * (i % 5) as f64;
        let y = if i < 5 { -0.6 } else { 0.6 };
        let th = if i < 5 { FRAC_PI_2 } else { -FRAC_PI_2 };
        robots.push_str(&format!("[[robots]]\nid = {i}\npose = [{x}, {y}, {th}]\n"));
        goals.push(format!("[{}, {}]", -x, -y));
    }
    format!(
        "duration_s = 60.0\nseed = 3\n{robots}\n[controller.go_to]\ngoals = [{}]\n",
        goals.join(", ")
    )
}

fn main() {
    let scene = Scene::parse(&scene(), "verify-bench.toml").expect("bench scene");
    let registry = ControllerRegistry::builtin();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("twin verify: 50 runs of a 10-robot, 60 s scene (1800 steps each), barriers off\n");
    println!(
        "{:>6}  {:>9}  {:>12}  {:>10}",
        "jobs", "time (s)", "runs/s", "speed-up"
    );
    let mut base = None;
    let mut jobs_list = vec![1];
    if cores > 1 {
        jobs_list.push(cores);
    }
    for jobs in jobs_list {
        let options = VerifyOptions {
            runs: 50,
            jobs,
            barriers: false,
        };
        let t = Instant::now();
        let v = verify(&scene, &registry, &options, &|_| {}).expect("verification runs");
        let secs = t.elapsed().as_secs_f64();
        let b = *base.get_or_insert(secs);
        println!(
            "{jobs:>6}  {secs:>9.3}  {:>12.1}  {:>9.2}x",
            50.0 / secs,
            b / secs
        );
        assert_eq!(v.runs, 50);
    }
    println!("\ntarget: 50 runs in at most 5 s on this machine");
}
