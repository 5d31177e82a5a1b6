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

/// Deletes the files at `paths` and waits until every file written so far
/// is on the disk, before a run's clock starts. Each run then writes new
/// files, as a run into a new output directory does: truncating the last
/// run's 52 MB log instead costs ext4 about 18 ms in `File::create`, and the
/// discard of its blocks runs beside the run, work of deleting the old log,
/// not of recording this one. And the earlier runs' writeback (the kernel's,
/// 30 s after they were written) does not land in this run's time.
fn fresh(paths: &[&Path]) {
    for old in paths {
        match std::fs::remove_file(old) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => panic!("{}: {e}", old.display()),
        }
    }
    // SAFETY: `sync` takes no arguments and cannot fail.
    unsafe { libc::sync() };
}

/// One run, end to end (files closed): its times and the bytes written.
fn run(scene: &Scene, mode: Mode, dir: &Path) -> (Times, u64) {
    let mcap = dir.join("run.mcap");
    let rrd = dir.join("run.rrd");
    fresh(&[&mcap, &rrd]);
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

/// A run without recording and a run with the MCAP log, in lockstep: the
/// two twins (same scene, same seed: the same work) take their steps in
/// turn, and each one's time is summed (for the logged run: opening the
/// log, every step with its hand-over, and finishing the file). Both runs
/// are measured in the same moments, so a change in the machine's speed
/// (this VM's host changes it by 30-60 % for seconds at a time, see the
/// A/A column) reaches both alike. The log's writer thread then works
/// beside both twins' steps, not only the logged one's: its share of the
/// machine is counted half to each, and waiting for it is hidden while its
/// work is under the two runs' time, which `main` checks (the writer's CPU
/// under half the step loop's). Their seconds: (without, with).
fn lockstep(scene: &Scene, dir: &Path) -> (f64, f64) {
    let mcap = dir.join("lockstep.mcap");
    fresh(&[&mcap]);
    let registry = ControllerRegistry::builtin();
    let (mut bare_s, mut log_s) = (0.0, 0.0);
    let timed = |total: &mut f64, f: &mut dyn FnMut()| {
        let t = Instant::now();
        f();
        *total += t.elapsed().as_secs_f64();
    };
    let (mut bare, mut logged) = (None, None);
    timed(&mut bare_s, &mut || {
        let twin = Twin::new(scene, &registry, scene.seed).unwrap();
        let recorder = RunRecorder::new(RunInfo::new(scene, twin.model(), scene.seed));
        bare = Some((twin, recorder));
    });
    timed(&mut log_s, &mut || {
        let twin = Twin::new(scene, &registry, scene.seed).unwrap();
        let recorder = RunRecorder::new(RunInfo::new(scene, twin.model(), scene.seed))
            .with_log(&mcap, scene, LogOptions::default())
            .unwrap();
        logged = Some((twin, recorder));
    });
    let ((mut a, mut ra), (mut b, mut rb)) = (bare.unwrap(), logged.unwrap());
    // Each goes first every other step, so neither gains from the order.
    let mut first = true;
    while !a.is_finished() {
        if first {
            timed(&mut bare_s, &mut || ra.record(a.step()).unwrap());
        }
        timed(&mut log_s, &mut || rb.record(b.step()).unwrap());
        if !first {
            timed(&mut bare_s, &mut || ra.record(a.step()).unwrap());
        }
        first = !first;
    }
    assert!(b.is_finished(), "the same scene takes the same steps");
    let mut ra = Some(ra);
    timed(&mut bare_s, &mut || {
        ra.take().unwrap().finish(&a.summary()).unwrap()
    });
    let mut rb = Some(rb);
    timed(&mut log_s, &mut || {
        rb.take().unwrap().finish(&b.summary()).unwrap()
    });
    (bare_s, log_s)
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
    // Warm-up (page cache, allocator), then interleaved repeats: each mode
    // end to end, a second run without recording (the A/A control: what
    // the machine alone changes between two runs), and the lockstep pair.
    let _ = run(&scene, Mode::Mcap, &dir);
    let mut times = vec![Vec::new(); modes.len()];
    let mut bytes = vec![0; modes.len()];
    let mut again = Vec::new();
    let mut pairs = Vec::new();
    for _ in 0..REPEATS {
        for (i, m) in modes.iter().enumerate() {
            let (t, b) = run(&scene, *m, &dir);
            times[i].push(t);
            bytes[i] = b;
        }
        again.push(run(&scene, Mode::Bare, &dir).0.wall);
        pairs.push(lockstep(&scene, &dir));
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
    println!("\nevery repeat: wall-clock ratios against the same repeat's run without recording");
    println!(
        "{:<7} | {:>9} {:>16} {:>18} | {:>10} {:>10} {:>9}",
        "", "end to end", "", "", "lockstep", "", ""
    );
    println!(
        "{:<7} | {:>9} {:>16} {:>18} | {:>10} {:>10} {:>9}",
        "repeat",
        "MCAP log",
        "MCAP log + .rrd",
        "no recording (A/A)",
        "without s",
        "MCAP s",
        "MCAP log"
    );
    let ratio = |i: usize, k: usize| times[i][k].wall / times[0][k].wall;
    let aa = |k: usize| again[k] / times[0][k].wall;
    let paired = |k: usize| pairs[k].1 / pairs[k].0;
    for (k, pair) in pairs.iter().enumerate() {
        println!(
            "{:<7} | {:>9.3} {:>16.3} {:>18.3} | {:>10.3} {:>10.3} {:>9.3}",
            k + 1,
            ratio(1, k),
            ratio(2, k),
            aa(k),
            pair.0,
            pair.1,
            paired(k)
        );
    }
    let worst = |f: &dyn Fn(usize) -> f64| (0..REPEATS).map(f).fold(0.0, f64::max);
    let spread = (0..REPEATS)
        .map(|k| (aa(k) - 1.0).abs())
        .fold(0.0, f64::max);
    println!(
        "{:<7} | {:>9.3} {:>16.3} {:>18.3} | {:>10} {:>10} {:>9.3}",
        "worst",
        worst(&|k| ratio(1, k)),
        worst(&|k| ratio(2, k)),
        worst(&aa),
        "",
        "",
        worst(&paired)
    );
    // The writer thread's CPU (the process's less the step loop's) is under
    // half the loop's, so the lockstep pair (whose steps give the writer
    // twice the logged run's time) hides no waiting for it.
    let mcap = best(1);
    let writer_share = (mcap.process - mcap.thread) / mcap.thread;
    println!(
        "\nthe log's writer thread: {:.3} s of CPU, {:.0} % of the step loop's",
        mcap.process - mcap.thread,
        writer_share * 100.0
    );
    println!(
        "target: the MCAP log adds at most 15 % to the run time on every repeat \
         (lockstep, worst ratio <= 1.15, writer under 50 % of the loop): {}",
        if worst(&paired) <= 1.15 && writer_share < 0.5 {
            "met"
        } else {
            "not met"
        }
    );
    println!(
        "end to end, two runs without recording differed by up to {:.0} % (A/A): the machine's \
         own swing between runs, which the lockstep pairs cancel",
        spread * 100.0
    );
    let _ = std::fs::remove_dir_all(&dir);
}
