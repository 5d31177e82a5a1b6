//! The `twin` command line, end to end.

use twin_tests::{png_size, rrd_verify, scratch, twin, twin_ok};

#[test]
fn run_json_has_the_documented_fields() {
    let out = scratch("run-json");
    let stdout = twin_ok(&[
        "run",
        "scenes/demo.toml",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON object");
    assert_eq!(v["steps"], 1200);
    assert!((v["sim_time_s"].as_f64().unwrap() - 40.0).abs() < 1e-9);
    assert!(v["safety_score"].is_number());
    let robots = v["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 8);
    for r in robots {
        for k in [
            "id",
            "damage_j",
            "safety_score",
            "modified_steps",
            "mean_deviation_mps",
            "max_deviation_mps",
        ] {
            assert!(!r[k].is_null(), "robot lacks {k}: {r}");
        }
    }
    assert!(v["min_pair_distance_m"].is_number());
    for k in [
        "outside_boundaries_steps",
        "too_close_steps",
        "actuator_limit_steps",
    ] {
        assert!(v["checks"][k].is_u64(), "checks lack {k}");
    }
    for k in twin_core::pipeline::Stage::ALL.map(twin_core::pipeline::Stage::name) {
        assert!(
            v["stage_time_s"][k].as_f64().unwrap() >= 0.0,
            "stage_time_s lacks {k}"
        );
    }
    // The same summary is written to the output folder.
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(file["steps"], v["steps"]);
}

#[test]
fn run_text_summary_reads_well() {
    let out = scratch("run-text");
    let stdout = twin_ok(&["run", "scenes/demo.toml", "--out", out.to_str().unwrap()]);
    for words in [
        "1200 steps",
        "damage D =",
        "safety score S =",
        "end-of-run checks",
        "time per stage",
        "physics",
    ] {
        assert!(stdout.contains(words), "summary lacks {words:?}:\n{stdout}");
    }
}

#[test]
fn same_seed_same_result_other_seed_other_result() {
    let out = scratch("seeds");
    let o = out.to_str().unwrap();
    let run = |seed: &str| -> serde_json::Value {
        serde_json::from_str(&twin_ok(&[
            "run",
            "scenes/demo.toml",
            "--json",
            "--seed",
            seed,
            "--out",
            o,
        ]))
        .unwrap()
    };
    let (a, b, c) = (run("5"), run("5"), run("6"));
    assert_eq!(a["robots"], b["robots"]);
    assert_ne!(a["robots"], c["robots"]);
}

#[test]
fn check_accepts_every_bundled_scene() {
    let scenes: Vec<String> = std::fs::read_dir(twin_tests::root().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    assert!(!scenes.is_empty());
    let mut args = vec!["check"];
    args.extend(scenes.iter().map(String::as_str));
    let stdout = twin_ok(&args);
    assert_eq!(
        stdout.lines().filter(|l| l.contains(": ok")).count(),
        scenes.len(),
        "{stdout}"
    );
}

#[test]
fn bad_scene_is_exit_code_2_with_location() {
    let dir = scratch("bad-scene");
    let path = dir.join("bad.toml");
    std::fs::write(&path, "duration_s = 5\n[[robots]]\nid = 0\npose = [0, 0, 0]\nspeed = 1\n[controller.constant]\ncommands = [[0, 0]]\n").unwrap();
    for cmd in ["check", "run"] {
        let out = twin(&[cmd, path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("bad.toml:5:1: field `robots[0].speed`: unknown field `speed`"),
            "{cmd}: {err}"
        );
    }
}

#[test]
fn scenes_lists_the_bundled_scenes() {
    let stdout = twin_ok(&["scenes"]);
    assert!(stdout.lines().any(|l| l.starts_with("demo ")), "{stdout}");
}

#[test]
fn operate_reports_cycles_and_writes_its_trace_plot_and_recording() {
    let out = scratch("operate-cli");
    let stdout = twin_ok(&[
        "operate",
        "scenes/operate3.toml",
        "--robots",
        "4",
        "--chargers",
        "5",
        "--hours",
        "0.5",
        "--faults",
        "freeze=0.2,pad=0.2",
        "--seed",
        "5",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["cycles"], 5, "{v}");
    let robots = v["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 4);
    let runs: u64 = robots
        .iter()
        .map(|r| r["experiments"].as_u64().unwrap())
        .sum();
    assert_eq!(runs, 3 * v["experiments"].as_u64().unwrap());
    for key in ["success_rate", "availability", "required_soc", "damage_j"] {
        assert!(v[key].is_number(), "{key}: {v}");
    }
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("operation.json")).unwrap())
            .unwrap();
    assert_eq!(file, v);
    // The trace: 30 min, samples at least 30 s apart (at most 61).
    let csv = std::fs::read_to_string(out.join("soc.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,soc_robot_0,soc_robot_1,soc_robot_2,soc_robot_3"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!((50..=61).contains(&rows.len()), "{} rows", rows.len());
    assert!(rows.windows(2).all(|w| w[1][0] > w[0][0]), "time goes on");
    assert!(rows.iter().flatten().all(|x| x.is_finite()));
    assert_eq!(png_size(&out.join("soc.png")), (1000, 560));
    // The recording, checked by rerun's own reader.
    rrd_verify(&out.join("operation.rrd"));

    // Bad fault settings: bad input, saying which.
    let bad = twin(&["operate", "scenes/operate3.toml", "--faults", "melt=0.1"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("melt"));
}
