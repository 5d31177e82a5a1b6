//! Recording overhead: 100 robots over 60 s of simulated time (barriers
//! off), run without recording, with the MCAP log (as `twin run` writes it:
//! encoded in the step loop, written on its own thread), and with the MCAP
//! log and a rerun `.rrd`, measured in the same process; ratios are against
//! the run without recording. Each mode runs `REPEATS` times, interleaved.
//!
//! Columns: wall-clock time of the run (fastest repeat: the least disturbed
//! by other work on the machine); CPU time of the step loop's thread (what
//! the run waits for when the writer thread has a core of its own); CPU
//! time of the whole process (all the work recording adds, every thread).
//! A second table gives every repeat's wall-clock ratios against the run
//! without recording of the same repeat, and the worst of them: the target
//! holds only if it holds on every repeat, not on the best one.
//!
//! `cargo bench -p twin-record --bench overhead`

use std::path::Path;
use std::time::Instant;

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_core::scene::bench::{CrossingCrowd, CrowdScene};
use twin_record::LogOptions;
use twin_record::schema::RunInfo;
use twin_rerun::{RunRecorder, Targets};

const ROBOTS: usize = 100;
const DURATION_S: f64 = 60.0;
const REPEATS: usize = 5;

/// `n` robots on a 0.25 m grid, each driving to the mirror of its start
/// (they cross, collide and push: barriers are off): the crowd of
/// twin-core's steps bench.
fn scene(n: usize) -> Scene {
    CrowdScene {
        crowd: &CrossingCrowd::new(n, 0.25, 1.6),
        name: Some("overhead"),
        duration_s: DURATION_S,
        seed: 1,
        safety: "enabled = false",
    }
    .scene("overhead.toml")
    .unwrap()
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Bare,
    Mcap,
    McapRrd,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Bare => "no recording",
            Mode::Mcap => "MCAP log",
            Mode::McapRrd => "MCAP log + .rrd",
        }
    }
}

/// CPU seconds of `clock` (a `CLOCK_*_CPUTIME_ID`).
fn cpu_s(clock: libc::clockid_t) -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write to.
    unsafe { libc::clock_gettime(clock, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Wall, step-loop thread CPU and process CPU seconds of one run.
#[derive(Clone, Copy, Default)]
struct Times {
    wall: f64,
    thread: f64,
    process: f64,
}

/// One run, end to end (files closed): its times and the bytes written.
fn run(scene: &Scene, mode: Mode, dir: &Path) -> (Times, u64) {
    let mcap = dir.join("run.mcap");
    let rrd = dir.join("run.rrd");
    let (thread0, process0) = (
        cpu_s(libc::CLOCK_THREAD_CPUTIME_ID),
        cpu_s(libc::CLOCK_PROCESS_CPUTIME_ID),
    );
    let t = Instant::now();
    let mut twin = Twin::new(scene, &ControllerRegistry::builtin(), scene.seed).unwrap();
    let mut recorder = RunRecorder::new(RunInfo::new(scene, twin.model(), scene.seed));
    if mode != Mode::Bare {
        recorder = recorder
            .with_log(&mcap, scene, LogOptions::default())
            .unwrap();
    }
    if mode == Mode::McapRrd {
        recorder = recorder.with_rerun(&Targets::rrd(&rrd), scene).unwrap();
    }
    while !twin.is_finished() {
        recorder.record(twin.step()).unwrap();
    }
    recorder.finish(&twin.summary()).unwrap();
    let times = Times {
        wall: t.elapsed().as_secs_f64(),
        thread: cpu_s(libc::CLOCK_THREAD_CPUTIME_ID) - thread0,
        process: cpu_s(libc::CLOCK_PROCESS_CPUTIME_ID) - process0,
    };
    let size = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
    let bytes = match mode {
        Mode::Bare => 0,
        Mode::Mcap => size(&mcap),
        Mode::McapRrd => size(&mcap) + size(&rrd),
    };
    (times, bytes)
}

fn min(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(f64::INFINITY, f64::min)
}

fn main() {
    let scene = scene(ROBOTS);
    let dir = std::env::temp_dir().join(format!("twin-overhead-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "recording overhead: {ROBOTS} robots, {DURATION_S} s simulated ({} steps), barriers off, \
         best of {REPEATS} (release build)\n",
        scene.steps()
    );
    let modes = [Mode::Bare, Mode::Mcap, Mode::McapRrd];
    // Warm-up (page cache, allocator), then interleaved repeats.
    let _ = run(&scene, Mode::Mcap, &dir);
    let mut times = vec![Vec::new(); modes.len()];
    let mut bytes = vec![0; modes.len()];
    for _ in 0..REPEATS {
        for (i, m) in modes.iter().enumerate() {
            let (t, b) = run(&scene, *m, &dir);
            times[i].push(t);
            bytes[i] = b;
        }
    }
    let best = |i: usize| Times {
        wall: min(times[i].iter().map(|t| t.wall)),
        thread: min(times[i].iter().map(|t| t.thread)),
        process: min(times[i].iter().map(|t| t.process)),
    };
    let base = best(0);
    println!(
        "{:<17} {:>7} {:>7} {:>10} {:>7} {:>10} {:>7} {:>6}",
        "mode", "wall s", "ratio", "loop cpu s", "ratio", "proc cpu s", "ratio", "MB"
    );
    for (i, m) in modes.iter().enumerate() {
        let t = best(i);
        println!(
            "{:<17} {:>7.3} {:>7.3} {:>10.3} {:>7.3} {:>10.3} {:>7.3} {:>6.1}",
            m.name(),
            t.wall,
            t.wall / base.wall,
            t.thread,
            t.thread / base.thread,
            t.process,
            t.process / base.process,
            bytes[i] as f64 / 1e6
        );
    }
    println!("\nevery repeat (wall-clock ratio against the same repeat's run without recording):");
    println!(
        "{:<7} {:>9} {:>16}",
        "repeat", "MCAP log", "MCAP log + .rrd"
    );
    let ratio = |i: usize, k: usize| times[i][k].wall / times[0][k].wall;
    for k in 0..REPEATS {
        println!("{:<7} {:>9.3} {:>16.3}", k + 1, ratio(1, k), ratio(2, k));
    }
    let worst = |i: usize| (0..REPEATS).map(|k| ratio(i, k)).fold(0.0, f64::max);
    println!("{:<7} {:>9.3} {:>16.3}", "worst", worst(1), worst(2));
    println!(
        "\ntarget: the MCAP log adds at most 15 % to the run time on every repeat \
         (worst ratio <= 1.15): {}",
        if worst(1) <= 1.15 { "met" } else { "not met" }
    );
    let _ = std::fs::remove_dir_all(&dir);
}
