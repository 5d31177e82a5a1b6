//! `twin run <scene> --bridge <config>` end to end: the bundled mixed scene
//! (3 physical, 7 virtual robots) against emulated GRITSBots behind a real bridge
//! over loopback UDP, shortened to 12 s (it runs in real time).

use twin_tests::{root, scratch, twin};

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
