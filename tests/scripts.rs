//! `twin run <script.py>`: the package's example scripts run in the twin
//! with their outcomes asserted, and every way a script can fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use twin_tests::{Rgb, python, root, scratch, twin_bin};

/// Runs `twin run <script> --out <out> <extra>` with the test venv's Python.
fn run_script(script: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(twin_bin())
        .current_dir(root())
        .arg("run")
        .arg(script)
        .arg("--out")
        .arg(out)
        .args(["--python"])
        .arg(python())
        .args(extra)
        .output()
        .expect("run twin")
}

fn example(name: &str) -> PathBuf {
    root().join("twin/python/examples").join(name)
}

fn failing(name: &str) -> PathBuf {
    root().join("tests/scripts").join(name)
}

fn summary(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary is JSON")
}

fn log(out: &Path) -> String {
    std::fs::read_to_string(out.join("log.txt")).expect("a readable log.txt")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The robots are at rest when the twin is done with them.
fn assert_stopped(s: &Value) {
    let stop = s["script"]["stop_steps"].as_u64().unwrap();
    assert!(stop <= 15, "{stop}");
    assert_eq!(s["script"]["robots_moving"], false, "{}", s["script"]);
}

#[test]
fn v2_barrier_example_crosses_without_contact_and_returns_its_data() {
    let out = scratch("v2-si-barriers");
    let o = run_script(&example("v2_si_barriers.py"), &out, &["--robots", "10"]);
    assert!(o.status.success(), "{}\n{}", stderr(&o), log(&out));
    let s = summary(&out);
    // 3000 iterations of the script, plus the drive-in from the chargers.
    let iterations = s["script"]["iterations"].as_u64().unwrap();
    assert!(iterations > 3000, "{iterations}");
    assert_eq!(s["script"]["api"], "v2");
    assert_eq!(
        s["damage_j"].as_f64().unwrap(),
        0.0,
        "damage: {}",
        s["damage_j"]
    );
    // The twin's safety stage keeps D_s between centres (noise on: 1 cm).
    let ds = s["safety"]["settings"]["safety_distance_m"]
        .as_f64()
        .unwrap();
    let closest = s["min_pair_distance_m"].as_f64().unwrap();
    assert!(closest >= ds - 0.01, "closest {closest} < D_s {ds}");
    let text = log(&out);
    assert!(
        text.contains("Initializing 10 robots to initial conditions..."),
        "{text}"
    );
    assert!(
        text.contains("At initial conditions... Starting Experiment"),
        "{text}"
    );
    assert!(
        text.contains("Your simulation took approximately"),
        "{text}"
    );
    assert!(
        text.contains("your script will run on the Robotarium!"),
        "{text}"
    );
    // poses.npy: 3000 steps of 3 x 10 poses, read back with numpy, and the
    // robots got across (each to within 10 cm of its opposite point).
    let data = out.join("data/poses.npy");
    assert!(
        data.is_file(),
        "no data file: {:?}",
        s["script"]["data_files"]
    );
    let check = Command::new(python())
        .args(["-c", "import numpy as np, sys; p = np.load(sys.argv[1]); print(p.shape); \
                      start = p[0, :2]; d = np.linalg.norm(p[:, :2] + start[None], axis=1).min(axis=0); print(d.max())"])
        .arg(&data)
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&check.stdout);
    let mut lines = printed.lines();
    assert_eq!(
        lines.next(),
        Some("(3000, 3, 10)"),
        "{printed}{}",
        stderr(&check)
    );
    let worst: f64 = lines.next().unwrap().parse().unwrap();
    assert!(
        worst < 0.1,
        "a robot never got within 10 cm of its goal: {worst}"
    );
    assert_stopped(&s);
}

#[test]
fn v2_plotting_example_draws_saves_and_reaches_its_goals() {
    let out = scratch("v2-plotting");
    let video = out.join("run.mp4");
    let o = run_script(
        &example("v2_plotting.py"),
        &out,
        &["--video", video.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}\n{}", stderr(&o), log(&out));
    let s = summary(&out);
    let text = log(&out);
    assert!(text.contains("reached the goals after"), "{text}");
    let steps: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix("reached the goals after "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(steps < 2000, "gave up at {steps}");
    for f in ["data/arena.png", "data/robot0_path.csv", "figure.png"] {
        assert!(out.join(f).is_file(), "{f} missing: {}", s["script"]);
    }
    assert!(
        s["script"]["figures"].as_u64().unwrap() >= 2,
        "{}",
        s["script"]["figures"]
    );
    // The figure the twin got is a PNG.
    let png = std::fs::read(out.join("figure.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The video is H.264, and it shows what the script drew on the arena,
    // as the projector does: the label "goal 0" the script wrote at
    // (-1.0, 0.62) after the drive-in is on the floor at the end, not at
    // the start (no robot passes there).
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=codec_name",
            "-of",
            "csv=p=0",
        ])
        .arg(&video)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "h264");
    let frames = out.join("frames");
    let o = Command::new(twin_bin())
        .args(["render"])
        .arg(out.join("run.mcap"))
        .args(["--png"])
        .arg(&frames)
        .args(["--width", "640", "--height", "400", "--fps", "5"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let mut pngs: Vec<PathBuf> = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    pngs.sort();
    let view = twin_render::TopView {
        fit_m: twin_render::RectM::ROBOTARIUM.grown(0.08),
    };
    let label = view.world_to_pixel([-1.0, 0.62], 640, 400);
    let first = Rgb::load(&pngs[0]);
    let last = Rgb::load(pngs.last().unwrap());
    let drawn = last.changed_near(&first, label, 12.0);
    assert!(
        drawn >= 20,
        "the projected figure is missing: {drawn} pixels changed at {label:?}"
    );
}

#[test]
fn v1_example_is_detected_and_speaks_v1() {
    let out = scratch("v1-swap");
    let o = run_script(&example("v1_swap.py"), &out, &[]);
    assert!(o.status.success(), "{}\n{}", stderr(&o), log(&out));
    let s = summary(&out);
    assert_eq!(s["script"]["api"], "v1");
    assert_eq!(s["damage_j"].as_f64().unwrap(), 0.0);
    let text = log(&out);
    assert!(text.starts_with("##### DEBUG OUTPUT #####"), "{text}");
    assert!(text.contains("when deployed on the Robotarium."), "{text}");
    assert!(out.join("data/final.npz").is_file());
    assert_eq!(s["verdict"]["api"], "v1");
}

#[test]
fn rules_of_the_api_are_kept_with_their_messages() {
    let out = scratch("rules");
    let o = run_script(&failing("rules.py"), &out, &[]);
    assert!(o.status.success(), "{}\n{}", stderr(&o), log(&out));
    let text = log(&out);
    assert!(
        text.contains("step first: Make sure you call get_poses before calling step()!"),
        "{text}"
    );
    assert!(
        text.contains("twice: Can only call get_poses() once per call of step()!"),
        "{text}"
    );
    // One step: 0.03 s, clean.
    assert!(
        text.contains("Your simulation took approximately 0.03 real seconds to execute."),
        "{text}"
    );
    assert!(
        text.contains(
            "No errors or warnings in your simulation!  Your script will run on the Robotarium!"
        ),
        "{text}"
    );
}

#[test]
fn a_crash_is_reported_with_the_exception_a_log_and_stopped_robots() {
    let out = scratch("crash");
    let o = run_script(&failing("crash.py"), &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("ZeroDivisionError"), "{e}");
    let text = log(&out);
    assert!(
        text.contains("about to fail") && text.contains("Traceback"),
        "{text}"
    );
    let s = summary(&out);
    assert_eq!(s["script"]["ending"]["kind"], "finished");
    assert_eq!(s["script"]["ending"]["reason"], "exception");
    assert_eq!(s["script"]["iterations"], 60);
    // The robots were driving at 0.1 m/s: the twin braked them.
    assert!(s["script"]["stop_steps"].as_u64().unwrap() > 0);
    assert_stopped(&s);
    assert!(out.join("run.mcap").is_file());
}

#[test]
fn a_hanging_script_meets_the_wall_clock_cap() {
    let out = scratch("hang");
    let o = run_script(&failing("hang.py"), &out, &["--max-wall-s", "10"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("wall-clock limit of 10 s"),
        "{}",
        stderr(&o)
    );
    assert!(log(&out).contains("hanging"));
    assert_eq!(summary(&out)["script"]["ending"]["kind"], "wall_clock");
}

#[test]
fn an_endless_loop_meets_the_wall_clock_cap() {
    let out = scratch("spin");
    let o = run_script(&failing("spin.py"), &out, &["--max-wall-s", "10"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert_eq!(summary(&out)["script"]["ending"]["kind"], "wall_clock");
}

#[test]
fn garbage_on_the_socket_is_a_protocol_error() {
    let out = scratch("garbage");
    let o = run_script(&failing("garbage.py"), &out, &[]);
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("broke the twin's protocol") && e.contains("0x77"),
        "{e}"
    );
    let s = summary(&out);
    assert_eq!(s["script"]["iterations"], 5);
    assert_stopped(&s);
}

#[test]
fn an_out_of_order_message_is_a_protocol_error() {
    let out = scratch("out-of-order");
    let o = run_script(&failing("out_of_order.py"), &out, &[]);
    assert_eq!(o.status.code(), Some(5), "{}", stderr(&o));
    assert!(stderr(&o).contains("STEP before INIT"), "{}", stderr(&o));
    assert!(!log(&out).contains("not reached"));
}

#[test]
fn too_many_robots_are_refused() {
    let out = scratch("too-many");
    let o = run_script(&failing("too_many.py"), &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // As the testbed's V2: its 22 charger slots cannot hold 30 robots.
    assert!(
        log(&out).contains("ValueError: Sample larger than population"),
        "{}",
        log(&out)
    );
    // The twin's own limit, for a script that gets past the package.
    let out = scratch("too-many-link");
    let o = run_script(&failing("too_many_link.py"), &out, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        log(&out).contains("TwinError: the twin runs 1 to 50 robots; the script asked for 51"),
        "{}",
        log(&out)
    );
    assert_eq!(
        summary(&out)["script"]["refusals"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    // The declared number of robots is held against the script's.
    let out = scratch("declared");
    let o = run_script(&example("v2_plotting.py"), &out, &["--robots", "3"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(log(&out).contains("MismatchingNumbers"), "{}", log(&out));
}

#[test]
fn stepping_past_the_declared_duration_is_stopped() {
    let out = scratch("overtime");
    let o = run_script(&failing("overtime.py"), &out, &["--duration-s", "1"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains("ExceededDuration"), "{}", stderr(&o));
    let s = summary(&out);
    // 1.5 x 1 s of 0.033 s steps: 45 allowed, the 46th ends the run.
    assert_eq!(s["script"]["iterations"], 46);
    assert!(log(&out).contains("ExceededDuration"));
}

#[test]
fn a_flood_of_output_is_cut_and_stopped() {
    let out = scratch("flood");
    let o = run_script(&failing("flood.py"), &out, &[]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let size = std::fs::metadata(out.join("log.txt")).unwrap().len();
    assert!(size > 16 << 20 && size < (16 << 20) + 4096, "{size}");
    assert!(log(&out).contains("the log keeps the first 16 MiB)\n"));
    assert_eq!(summary(&out)["script"]["log"]["truncated"], true);
}

#[test]
fn a_script_without_debug_still_gets_a_summary() {
    let out = scratch("no-debug");
    let o = run_script(&failing("no_debug.py"), &out, &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["script"]["verdict_requested"], false);
    assert_eq!(s["script"]["iterations"], 30);
    assert!(s["verdict"]["passed"].as_bool().unwrap());
}

/// Runs `twin <args>` with the certificates kept in `cache`.
fn twin_cached(args: &[&std::ffi::OsStr], cache: &Path) -> Output {
    Command::new(twin_bin())
        .current_dir(root())
        .args(args)
        .env("TWIN_CACHE_DIR", cache)
        .output()
        .expect("run twin")
}

#[test]
fn same_script_and_seed_same_run() {
    let a = scratch("det-a");
    let b = scratch("det-b");
    let c = scratch("det-c");
    let script = failing("wander.py");
    for (out, seed) in [(&a, "3"), (&b, "3"), (&c, "4")] {
        let o = run_script(&script, out, &["--seed", seed]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (sa, sb, sc) = (summary(&a), summary(&b), summary(&c));
    for key in ["damage_j", "steps", "checks", "min_pair_distance_m"] {
        assert_eq!(sa[key], sb[key], "{key}");
    }
    let poses = |s: &Value| -> Vec<Value> {
        s["robots"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["final_pose"].clone())
            .collect()
    };
    assert_eq!(poses(&sa), poses(&sb));
    // The script's own random goals follow the seed, and so does the run.
    let goals = |d: &Path| {
        log(d)
            .lines()
            .find(|l| l.starts_with("goals"))
            .unwrap()
            .to_string()
    };
    assert_eq!(goals(&a), goals(&b));
    assert_ne!(goals(&a), goals(&c));
    assert_ne!(poses(&sa), poses(&sc));
}

#[test]
fn verification_of_a_script_does_not_depend_on_workers_and_binds_its_content() {
    let cache = scratch("verify-cache");
    let script = failing("wander.py");
    let py = python();
    let verify = |jobs: &str, out: &Path, runs: &str| {
        let o = twin_cached(
            &[
                "verify".as_ref(),
                script.as_os_str(),
                "--runs".as_ref(),
                runs.as_ref(),
                "--jobs".as_ref(),
                jobs.as_ref(),
                "--json".as_ref(),
                "--python".as_ref(),
                py.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            &cache,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<Value>(&o.stdout).unwrap()
    };
    let v1 = verify("1", &scratch("verify-1"), "4");
    let v2 = verify("2", &scratch("verify-2"), "4");
    assert_eq!(v1["runs"], 4);
    for key in [
        "damage_j",
        "safety_score",
        "robots",
        "checks",
        "min_pair_distance_m",
        "scene_hash",
    ] {
        assert_eq!(v1[key], v2[key], "{key}");
    }
    assert_eq!(v1["robots"].as_array().unwrap().len(), 4);

    // In a world without online barriers the script runs only with a
    // passing verification of its exact content (50 runs).
    let world = failing("no_barriers.toml");
    let run = |script: &Path| {
        twin_cached(
            &[
                "run".as_ref(),
                script.as_os_str(),
                "--scene".as_ref(),
                world.as_os_str(),
                "--python".as_ref(),
                py.as_os_str(),
                "--out".as_ref(),
                scratch("bypass-run").as_os_str(),
            ],
            &cache,
        )
    };
    let refused = run(&script);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    assert!(
        stderr(&refused).contains("twin verify"),
        "{}",
        stderr(&refused)
    );
    let o = twin_cached(
        &[
            "verify".as_ref(),
            script.as_os_str(),
            "--scene".as_ref(),
            world.as_os_str(),
            "--runs".as_ref(),
            "50".as_ref(),
            "--python".as_ref(),
            py.as_os_str(),
            "--out".as_ref(),
            scratch("verify-50").as_os_str(),
        ],
        &cache,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ran = run(&script);
    assert!(ran.status.success(), "{}", stderr(&ran));
    // An edited script is another experiment.
    let edited = scratch("edited").join("wander.py");
    let mut text = std::fs::read_to_string(&script).unwrap();
    text.push_str("# edited\n");
    std::fs::write(&edited, text).unwrap();
    let refused = run(&edited);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
}
