//! Recordings end to end: `twin run` writes an MCAP log that the
//! independent `mcap` reader opens with the documented channels, schemas and
//! counts; `--rrd` writes a recording that rerun's own CLI (same version as
//! the crate) verifies and that has the documented entities; `twin replay`
//! makes the same recording from the log; a run killed midway leaves a log
//! that reads up to its last chunk.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use twin_tests::{cycle3_script, python, root, rrd_verify, scratch, twin, twin_ok};

/// The `rerun` CLI next to the test venv's python.
fn rerun() -> PathBuf {
    python().with_file_name("rerun")
}

/// The steps a run in `out` took (its `summary.json`).
fn steps(out: &Path) -> u64 {
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str::<Value>(&text).unwrap()["steps"]
        .as_u64()
        .unwrap()
}

/// The rerun CLI, with its usage analytics off (it reads `CI` for that).
fn rerun_cmd() -> Command {
    let mut c = Command::new(rerun());
    c.env("CI", "1");
    c
}

fn run_cmd(cmd: &mut Command) -> (bool, String) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

/// The Python reader's view of a log.
fn mcap_check(log: &Path) -> Value {
    let script = root().join("tests/py/mcap_check.py");
    let (ok, text) = run_cmd(
        Command::new(python())
            .arg(script)
            .arg(log)
            .arg((1.0f64 / 30.0).to_string()),
    );
    assert!(ok, "the mcap reader failed:\n{text}");
    serde_json::from_str(text.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn demo(out: &Path, extra: &[&str]) -> String {
    let mut args = vec!["run", "scenes/demo.toml", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    twin_ok(&args)
}

const PER_STEP: [(&str, &str); 9] = [
    ("/twin/poses/true", "foxglove.PosesInFrame"),
    ("/twin/poses/observed", "foxglove.PosesInFrame"),
    ("/twin/state", "twin.RobotState"),
    ("/twin/commands", "twin.Commands"),
    ("/twin/barrier", "twin.Barrier"),
    ("/twin/contacts", "twin.Contacts"),
    ("/twin/damage", "twin.Damage"),
    ("/twin/checks", "twin.StepChecks"),
    ("/twin/timing", "twin.StageTimes"),
];

#[test]
fn run_writes_an_mcap_log_the_mcap_reader_opens() {
    let out = scratch("mcap-log");
    let stdout = demo(&out, &[]);
    let log = out.join("run.mcap");
    assert!(
        stdout.contains("run.mcap"),
        "the summary lists the log:\n{stdout}"
    );
    let demo_steps = steps(&out);
    let v = mcap_check(&log);
    assert_eq!(v["profile"], "twin");
    assert_eq!(v["stopped"], Value::Null, "{v}");
    assert_eq!(
        v["problems"],
        serde_json::json!([]),
        "messages match their schemas"
    );
    let ch = &v["channels"];
    for (topic, schema) in PER_STEP {
        let c = &ch[topic];
        assert_eq!(c["schema"], schema, "{topic}");
        assert_eq!(c["schema_encoding"], "protobuf", "{topic}");
        assert_eq!(c["message_encoding"], "protobuf", "{topic}");
        assert_eq!(c["count"], demo_steps, "{topic}: one message per step");
        assert_eq!(c["in_order"], true, "{topic}: sequence k at t_k");
        assert_eq!(v["stats"][topic], demo_steps, "{topic} in the summary");
    }
    for (topic, schema) in [
        ("/twin/run", "twin.RunInfo"),
        ("/twin/arena", "foxglove.SceneUpdate"),
        ("/twin/summary", "twin.RunEnd"),
    ] {
        assert_eq!(ch[topic]["schema"], schema);
        assert_eq!(ch[topic]["schema_encoding"], "jsonschema", "{topic}");
        assert_eq!(ch[topic]["message_encoding"], "json", "{topic}");
        assert_eq!(ch[topic]["count"], 1, "{topic}");
    }
    assert_eq!(ch["/twin/battery"]["schema"], "twin.Battery");
    assert_eq!(ch["/twin/battery"]["message_encoding"], "protobuf");
    assert_eq!(ch["/twin/checks/events"]["schema"], "foxglove.Log");
    assert!(ch["/twin/checks/events"]["count"].as_u64().unwrap() >= 1);
    assert_eq!(
        ch.as_object().unwrap().len(),
        14,
        "no undocumented channels (batteries are on by default: /twin/battery)"
    );
    assert_eq!(v["robots"], 8, "poses per message");
    assert_eq!(v["safe_entries"], 16, "[v, omega] per robot");
    // The scene, byte for byte, and the metadata.
    let scene = std::fs::read_to_string(root().join("scenes/demo.toml")).unwrap();
    let att = &v["attachments"][0];
    assert_eq!(att["name"], "scene.toml");
    assert_eq!(att["media_type"], "application/toml");
    assert_eq!(att["data"], scene.as_str());
    assert_eq!(v["metadata"]["twin.run"]["seed"], "42");
    assert_eq!(v["metadata"]["twin.run"]["steps"], demo_steps.to_string());
}

#[test]
fn no_log_writes_no_log() {
    let out = scratch("no-log");
    demo(&out, &["--no-log"]);
    assert!(!out.join("run.mcap").exists());
    assert!(out.join("summary.json").exists());
}

#[test]
fn same_seed_same_log_apart_from_wall_clock_timings() {
    let out = scratch("determinism");
    let (a, b) = (out.join("a"), out.join("b"));
    demo(&a, &[]);
    demo(&b, &[]);
    let script = r#"
import sys
from mcap.reader import make_reader
def read(p):
    with open(p, "rb") as f:
        return [(c.topic, m.sequence, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()
                if c.topic != "/twin/timing"]
a, b = read(sys.argv[1]), read(sys.argv[2])
print(len(a), a == b)
"#;
    let (ok, text) = run_cmd(
        Command::new(python())
            .args(["-c", script])
            .arg(a.join("run.mcap"))
            .arg(b.join("run.mcap")),
    );
    assert!(ok, "{text}");
    assert!(text.trim().ends_with("True"), "the logs differ: {text}");
}

#[test]
fn the_rerun_cli_is_the_crates_version() {
    let (ok, text) = run_cmd(rerun_cmd().arg("--version"));
    assert!(ok && text.contains("0.36.3"), "{text}");
}

#[test]
fn rrd_verifies_and_has_the_documented_entities() {
    let out = scratch("rrd");
    let rrd = out.join("demo.rrd");
    let stdout = demo(&out, &["--rrd", rrd.to_str().unwrap()]);
    assert!(stdout.contains("demo.rrd"), "{stdout}");
    rrd_verify(&rrd);
    let (ok, text) = run_cmd(rerun_cmd().args(["rrd", "print", "-v"]).arg(&rrd));
    assert!(ok, "{text}");
    let documented = [
        "arena/boundary",
        "arena/obstacles",
        "arena/chargers",
        "arena/robots",
        "arena/robots/heading",
        "arena/robots/observed",
        "arena/robots/safety_distance",
        "arena/commands/nominal",
        "arena/commands/safe",
        "arena/contacts",
        "arena/contacts/impulses",
        "arena/trajectories/0",
        "metrics/damage_j",
        "metrics/safety_score",
        "metrics/barrier/deviation_mps",
        "metrics/barrier/modified_robots",
        "metrics/experiment/safety_score",
        "metrics/min_pair_distance_m",
        "metrics/stage_time_s",
        "events/checks",
        "scene",
    ];
    for path in documented {
        assert!(
            text.contains(&format!("/{path}")),
            "no entity /{path} in:\n{}",
            &text[..text.len().min(4000)]
        );
    }
    let (ok, text) = run_cmd(rerun_cmd().args(["rrd", "print", "-vv"]).arg(&rrd));
    assert!(ok, "{text}");
    for timeline in ["step", "sim_time"] {
        assert!(
            text.contains(&format!("index_name: {timeline}")),
            "no timeline {timeline}"
        );
    }
    assert!(
        !text.contains("index_name: log_time"),
        "no wall-clock timeline"
    );
}

#[test]
fn replay_equals_the_live_recording() {
    let out = scratch("replay");
    let live = out.join("live.rrd");
    demo(&out, &["--rrd", live.to_str().unwrap()]);
    let replayed = out.join("replay.rrd");
    let stdout = twin_ok(&[
        "replay",
        out.join("run.mcap").to_str().unwrap(),
        "--rrd",
        replayed.to_str().unwrap(),
    ]);
    let n = steps(&out);
    assert!(
        stdout.contains(&format!("replayed {n} of {n} steps")),
        "{stdout}"
    );
    rrd_verify(&replayed);
    let compare = |a: &Path, b: &Path| {
        run_cmd(
            rerun_cmd()
                .args(["rrd", "compare", "--unordered"])
                .arg(a)
                .arg(b),
        )
    };
    let (same, text) = compare(&live, &replayed);
    assert!(same, "the replay differs from the live recording:\n{text}");
    // The comparison is not vacuous: another seed gives another recording.
    let other = out.join("other");
    let other_rrd = out.join("other.rrd");
    demo(
        &other,
        &["--seed", "7", "--rrd", other_rrd.to_str().unwrap()],
    );
    let (same, _) = compare(&live, &other_rrd);
    assert!(!same, "recordings of different seeds compare equal");
}

#[test]
fn replay_of_a_bad_file_is_an_input_error() {
    let out = scratch("replay-bad");
    let bad = out.join("bad.mcap");
    std::fs::write(&bad, b"not an mcap file").unwrap();
    let o = twin(&["replay", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not an MCAP file") && err.contains("bad.mcap"),
        "{err}"
    );
}

#[test]
fn connect_without_a_viewer_fails_fast_and_clearly() {
    let out = scratch("connect");
    let _ = twin_tests::twin_bin(); // built before the clock starts
    let started = std::time::Instant::now();
    // A port nothing listens on.
    let o = twin(&[
        "run",
        "scenes/demo.toml",
        "--out",
        out.to_str().unwrap(),
        "--connect",
        "127.0.0.1:9",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no rerun viewer is listening"), "{err}");
    assert!(started.elapsed().as_secs() < 20, "it did not hang");
}

/// A demo-like scene that runs for a long time.
fn long_scene(dir: &Path) -> PathBuf {
    let demo = std::fs::read_to_string(root().join("scenes/demo.toml")).unwrap();
    let long: String = demo
        .lines()
        .map(|l| {
            if l.starts_with("duration_s") {
                "duration_s = 3600.0"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_ne!(long, demo);
    let path = dir.join("long.toml");
    std::fs::write(&path, long).unwrap();
    path
}

#[test]
fn a_run_killed_midway_leaves_a_log_that_reads_up_to_its_last_chunk() {
    let out = scratch("killed");
    let scene = long_scene(&out);
    let mut child = Command::new(twin_tests::twin_bin())
        .current_dir(root())
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .spawn()
        .unwrap();
    let log = out.join("run.mcap");
    let started = std::time::Instant::now();
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < 400_000 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the long run ended before it was killed"
        );
        assert!(started.elapsed().as_secs() < 120, "the log does not grow");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL: no chance to finish the file
    child.wait().unwrap();
    // The independent reader reads it up to the cut...
    let v = mcap_check(&log);
    let steps = v["channels"]["/twin/commands"]["count"].as_u64().unwrap();
    assert!(steps >= 30, "{v}");
    for (topic, _) in PER_STEP {
        assert_eq!(
            v["channels"][topic]["count"], steps,
            "{topic}: whole steps only"
        );
    }
    // ... and so does the twin's: replay says it was cut short.
    let stdout = twin_ok(&[
        "replay",
        log.to_str().unwrap(),
        "--rrd",
        out.join("killed.rrd").to_str().unwrap(),
    ]);
    assert!(
        stdout.contains(&format!("replayed {steps} of 108000 steps")),
        "{stdout}"
    );
    assert!(stdout.contains("cut short"), "{stdout}");
    rrd_verify(&out.join("killed.rrd"));
}

/// A short experiment for `--cycle`: 3 robots near the arena's middle.
const CYCLE_SCENE: &str = r#"
name = "cycle3"
duration_s = 4.0
seed = 3
[safety]
enabled = true
safety_distance_m = 0.15
[[robots]]
id = 0
pose = [-0.4, 0.0, 0.0]
[[robots]]
id = 1
pose = [0.0, 0.3, 1.5708]
[[robots]]
id = 2
pose = [0.4, 0.0, 3.1416]
[controller.constant]
commands = [[0.05, 0.2], [0.05, -0.2], [0.05, 0.2]]
"#;

/// A `--cycle` run's `cycle.json` in `out`, after checking that every one
/// of its `robots` left its pad, reached its initial conditions, ran the
/// experiment and docked again, and that the run's log (read by the
/// independent MCAP reader) is valid and holds every step of the cycle:
/// the drive-in, the experiment and the return. Also gives that number of
/// steps.
fn cycle_docked_and_logged(out: &Path, robots: usize) -> (Value, u64) {
    let cycle: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("cycle.json")).unwrap()).unwrap();
    assert_eq!(cycle["drive_in_done"], true, "{cycle}");
    let list = cycle["robots"].as_array().unwrap();
    assert_eq!(list.len(), robots, "{cycle}");
    for r in list {
        assert_eq!(r["outcome"]["outcome"], "docked", "{r}");
    }
    let steps = ["drive_in_steps", "experiment_steps", "return_steps"]
        .iter()
        .map(|k| cycle[k].as_u64().unwrap())
        .sum::<u64>();
    let v = mcap_check(&out.join("run.mcap"));
    assert_eq!(v["problems"], serde_json::json!([]), "{v}");
    assert_eq!(v["channels"]["/twin/poses/true"]["count"], steps, "{v}");
    assert_eq!(v["robots"], robots, "{v}");
    (cycle, steps)
}

#[test]
fn run_as_a_maintenance_cycle_drives_from_the_pads_and_docks_again() {
    let out = scratch("run-cycle");
    let scene = out.join("cycle3.toml");
    std::fs::write(&scene, CYCLE_SCENE).unwrap();
    let stdout = twin_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--cycle",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let summary: Value = serde_json::from_str(&stdout).unwrap();
    let (cycle, steps) = cycle_docked_and_logged(&out, 3);
    assert_eq!(cycle["experiment_steps"], 120, "{cycle}");
    let pads = cycle["pads"].as_array().unwrap();
    assert_eq!(pads.len(), 3, "the testbed's slots, one per robot");
    // The summary covers the whole cycle, safely.
    assert_eq!(summary["steps"], steps, "{summary}");
    assert_eq!(summary["damage_j"], 0.0);
    assert!(summary["min_pair_distance_m"].as_f64().unwrap() >= 0.15 - 1e-3);

    // A robot too low for a whole cycle is not taken, and said so.
    let low = out.join("low.toml");
    std::fs::write(
        &low,
        CYCLE_SCENE.replace("id = 1\n", "id = 1\nsoc = 0.05\n"),
    )
    .unwrap();
    let r = twin(&["run", low.to_str().unwrap(), "--cycle"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("robot 1 (5 %)"), "{err}");
}

#[test]
fn a_script_runs_as_a_maintenance_cycle_on_its_own_clock() {
    let out = scratch("script-cycle");
    let script = out.join("cycle3.py");
    std::fs::write(&script, cycle3_script(150)).unwrap();
    let stdout = twin_ok(&[
        "run",
        script.to_str().unwrap(),
        "--cycle",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stdout.contains("3/3 robots docked and charging"),
        "{stdout}"
    );
    // The script's steps (its own initialization and 150 iterations) are
    // the experiment's; the log holds the drive-in and the return too.
    let (cycle, steps) = cycle_docked_and_logged(&out, 3);
    let experiment = cycle["experiment_steps"].as_u64().unwrap();
    assert!(experiment >= 150, "{cycle}");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], steps, "{summary}");
    assert_eq!(summary["damage_j"], 0.0, "{summary}");
}
