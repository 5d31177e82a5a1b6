//! `twin run <scene> --bridge <config>` end to end: the bundled mixed scene
//! (3 physical, 7 virtual robots) against emulated GRITSBots behind a real bridge
//! over loopback UDP, shortened to 12 s (it runs in real time); and an `rps`
//! script whose robots are partly physical (`--physical`), also as a maintenance
//! cycle (`--cycle`: about 50 s in real time).

use twin_tests::{cycle3_script, python, root, scratch, twin};

/// The bundled mixed scene with a shorter duration, in `dir`.
fn short_scene(dir: &std::path::Path, duration_s: f64) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("hwbridge/config/swap10_mixed.toml")).unwrap();
    let text = text.replace("duration_s = 30.0", &format!("duration_s = {duration_s}"));
    let path = dir.join("swap10_mixed.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_mixed_run_drives_emulated_physical_robots_and_records_which_is_which() {
    let out = scratch("mixed-run");
    let scene = short_scene(&out, 12.0);
    let run = twin(&[
        "run",
        scene.to_str().unwrap(),
        "--bridge",
        "hwbridge/config/emulated.toml",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["steps"], 360);
    let robots = v["robots"].as_array().unwrap();
    let kinds: Vec<&str> = robots.iter().map(|r| r["kind"].as_str().unwrap()).collect();
    assert_eq!(
        kinds,
        [
            "physical", "virtual", "virtual", "physical", "virtual", "virtual", "physical",
            "virtual", "virtual", "virtual"
        ]
    );
    for r in robots {
        assert_eq!(r["lost_steps"], 0, "{r}");
    }
    // D_s = 0.2 m; the twin's own tests allow one frame of camera noise (5 mm).
    let closest = v["min_pair_distance_m"].as_f64().unwrap();
    assert!(closest >= 0.195, "closest pair {closest} m");
    assert_eq!(v["damage_j"], 0.0);

    // The bridge's report: every physical robot registered once, was commanded
    // every step, and the run ended with a stop.
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bridge.json")).unwrap()).unwrap();
    let links = b["report"]["robots"].as_array().unwrap();
    let ids: Vec<u64> = links.iter().map(|r| r["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [0, 3, 6]);
    for r in links {
        assert_eq!(r["link"]["registrations"], 1, "{r}");
        assert!(r["link"]["commands_sent"].as_u64().unwrap() >= 350, "{r}");
        assert!(r["link"]["heartbeats"].as_u64().unwrap() >= 10, "{r}");
    }
    let events = b["events"].as_array().unwrap();
    assert!(events.iter().any(|e| e["event"] == "finished"));
    assert!(!events.iter().any(|e| e["event"] == "lost"), "{events:?}");
    // The MCAP log is written alongside (its reader tests check its contents).
    assert!(std::fs::metadata(out.join("run.mcap")).unwrap().len() > 1000);
}

#[test]
fn a_bridge_without_physical_robots_is_bad_input() {
    let out = scratch("mixed-none");
    let run = twin(&[
        "run",
        "scenes/demo.toml",
        "--bridge",
        "hwbridge/config/emulated.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("physical"), "{err}");
    let run = twin(&["run", "scenes/demo.toml", "--bridge", "nowhere.toml"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("nowhere.toml"));
}

/// `twin run tests/scripts/wander.py` with the emulated bridge driving `physical`.
fn wander_with_physical(physical: &str, out: &std::path::Path) -> std::process::Output {
    let python = python();
    twin(&[
        "run",
        "tests/scripts/wander.py",
        "--python",
        python.to_str().unwrap(),
        "--bridge",
        "hwbridge/config/emulated.toml",
        "--physical",
        physical,
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn a_script_drives_the_robots_it_names_physical_through_the_bridge() {
    let out = scratch("mixed-script");
    // Four robots to random goals for 200 iterations (6.7 s in real time).
    let run = wander_with_physical("0,2", &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["script"]["ending"]["kind"], "finished", "{}", v["script"]);
    assert_eq!(v["script"]["iterations"], 200);
    let robots = v["robots"].as_array().unwrap();
    let kinds: Vec<&str> = robots.iter().map(|r| r["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["physical", "virtual", "physical", "virtual"]);
    for r in robots {
        assert_eq!(r["lost_steps"], 0, "{r}");
    }
    assert_eq!(v["damage_j"], 0.0);
    // The robots the script drives went to its goals: the emulated ones too.
    let log = std::fs::read_to_string(out.join("log.txt")).unwrap();
    let goals: Vec<Vec<f64>> = log
        .lines()
        .find_map(|l| l.strip_prefix("goals "))
        .map(|g| serde_json::from_str(g).unwrap())
        .unwrap_or_else(|| panic!("no goals in the log:\n{log}"));
    let start = [-0.6, -0.2, 0.2, 0.6];
    for (i, r) in robots.iter().enumerate() {
        let p = r["final_pose"].as_array().unwrap();
        let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        let (gx, gy) = (goals[0][i], goals[1][i]);
        let left = (x - gx).hypot(y - gy);
        let was = (start[i] - gx).hypot(gy);
        // 6.7 s at the certificate's pace: each closes 0.28 to 0.6 m.
        assert!(
            left < was - 0.2,
            "robot {i}: {left} m from its goal, {was} m at the start"
        );
    }
    // The bridge drove robots 0 and 2, every step.
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bridge.json")).unwrap()).unwrap();
    let links = b["report"]["robots"].as_array().unwrap();
    let ids: Vec<u64> = links.iter().map(|r| r["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [0, 2]);
    for r in links {
        assert_eq!(r["link"]["registrations"], 1, "{r}");
        assert!(r["link"]["commands_sent"].as_u64().unwrap() >= 200, "{r}");
    }
}

#[test]
fn physical_robots_a_script_does_not_have_or_a_scene_marks_itself_are_bad_input() {
    let out = scratch("mixed-script-bad");
    // The script creates 4 robots: robot 7 is not one of them.
    let run = wander_with_physical("1,7", &out);
    assert!(!run.status.success());
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("physical robot 7 named, but the script creates 4 robots"),
        "{summary}"
    );
    // A scene says which robots are physical itself.
    let run = twin(&[
        "run",
        "scenes/demo.toml",
        "--bridge",
        "hwbridge/config/emulated.toml",
        "--physical",
        "0",
    ]);
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("kind = \"physical\""), "{err}");
    // Without a bridge, nothing drives them.
    let run = twin(&["run", "tests/scripts/wander.py", "--physical", "0"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("--bridge"));
}

#[test]
fn a_script_with_a_physical_robot_runs_as_a_maintenance_cycle() {
    let out = scratch("mixed-script-cycle");
    let script = out.join("cycle3.py");
    std::fs::write(&script, cycle3_script(60)).unwrap();
    let python = python();
    let run = twin(&[
        "run",
        script.to_str().unwrap(),
        "--python",
        python.to_str().unwrap(),
        "--bridge",
        "hwbridge/config/emulated.toml",
        "--physical",
        "1",
        "--cycle",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("3/3 robots docked and charging"),
        "{stdout}"
    );
    // Every robot, the emulated physical one too, left its pad, reached the
    // script's initial conditions and docked again (the physical one judged by
    // what its firmware reports).
    let cycle: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("cycle.json")).unwrap()).unwrap();
    assert_eq!(cycle["drive_in_done"], true, "{cycle}");
    let list = cycle["robots"].as_array().unwrap();
    assert_eq!(list.len(), 3, "{cycle}");
    for r in list {
        assert_eq!(r["outcome"]["outcome"], "docked", "{r}");
    }
    assert!(cycle["experiment_steps"].as_u64().unwrap() >= 60, "{cycle}");
    let steps = ["drive_in_steps", "experiment_steps", "return_steps"]
        .iter()
        .map(|k| cycle[k].as_u64().unwrap())
        .sum::<u64>();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["script"]["ending"]["kind"], "finished", "{}", v["script"]);
    let kinds: Vec<&str> = v["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["virtual", "physical", "virtual"]);
    assert_eq!(v["damage_j"], 0.0, "{v}");
    // The bridge drove robot 1 through the whole cycle.
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("bridge.json")).unwrap()).unwrap();
    let links = b["report"]["robots"].as_array().unwrap();
    assert_eq!(links.len(), 1, "{b}");
    assert_eq!(links[0]["id"], 1);
    assert_eq!(links[0]["link"]["registrations"], 1, "{}", links[0]);
    let commanded = links[0]["link"]["commands_sent"].as_u64().unwrap();
    assert!(
        commanded + 5 >= steps,
        "{commanded} commands for {steps} steps"
    );
}
