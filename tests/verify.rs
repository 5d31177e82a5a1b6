//! `twin verify`: Monte Carlo verification decides whether a scene may run
//! without online barriers, and `twin run` holds scenes to it.

use std::path::Path;

use twin_tests::{scratch, twin_env};

/// Two robots swap places. `lanes_m` = 0 drives them head-on through each
/// other; a lateral offset makes them pass side by side. The damage
/// thresholds are the paper's (its GRITSBot's kinetic energy at 0.1 m/s),
/// under which a head-on hit at 0.15 m/s is a failure; the default ones
/// (at the model's top speed) forgive one such hit.
fn swap_scene(lanes_m: f64) -> String {
    format!(
        r#"name = "swap2"
duration_s = 20.0
seed = 11
[safety]
enabled = false
[damage]
d_max_j = 0.0006
robot_d_max_j = 0.0003
[[robots]]
id = 0
pose = [-0.8, {a}, 0.0]
[[robots]]
id = 1
pose = [0.8, {b}, 3.14159]
[controller.go_to]
goals = [[0.8, {a}], [-0.8, {b}]]
max_speed_mps = 0.15
"#,
        a = lanes_m,
        b = -lanes_m
    )
}

fn verify_json(scene: &Path, jobs: &str, cache: &Path, out: &Path) -> serde_json::Value {
    let o = twin_env(
        &[
            "verify",
            scene.to_str().unwrap(),
            "--runs",
            "50",
            "--jobs",
            jobs,
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
        &[("TWIN_CACHE_DIR", cache.as_os_str())],
    );
    assert!(
        o.status.success(),
        "verify failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

fn run_code(scene: &Path, cache: &Path, out: &Path) -> (Option<i32>, String) {
    let o = twin_env(
        &[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[("TWIN_CACHE_DIR", cache.as_os_str())],
    );
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn colliding_scene_fails_fixed_scene_passes_and_jobs_do_not_matter() {
    let dir = scratch("verify");
    let cache = dir.join("cache");
    let (bad, good) = (dir.join("bad.toml"), dir.join("good.toml"));
    std::fs::write(&bad, swap_scene(0.0)).unwrap();
    std::fs::write(&good, swap_scene(0.15)).unwrap();

    let b1 = verify_json(&bad, "1", &cache, &dir.join("b1"));
    let b2 = verify_json(&bad, "2", &cache, &dir.join("b2"));
    assert_eq!(b1, b2, "results depend on --jobs");
    assert_eq!(b1["runs"], 50);
    assert_eq!(b1["barriers"], false);
    assert_eq!(b1["may_run_without_barriers"], false, "{b1}");
    assert!(b1["damage_j"]["mean"].as_f64().unwrap() > 0.0);
    assert!(b1["runs_with_damage"].as_u64().unwrap() > 40);
    assert!(b1["checks"]["too_close_steps"].as_u64().unwrap() > 0);
    for k in ["mean", "std", "min", "max", "ci95"] {
        assert!(!b1["safety_score"][k].is_null(), "S lacks {k}");
        assert!(
            !b1["robots"][0]["safety_score"][k].is_null(),
            "s_0 lacks {k}"
        );
    }
    assert!(
        b1["reasons"][0].as_str().unwrap().contains("<= 0"),
        "{}",
        b1["reasons"]
    );

    let g1 = verify_json(&good, "1", &cache, &dir.join("g1"));
    let g2 = verify_json(&good, "2", &cache, &dir.join("g2"));
    assert_eq!(g1, g2, "results depend on --jobs");
    assert_eq!(g1["may_run_without_barriers"], true, "{g1}");
    assert_eq!(g1["damage_j"]["max"], 0.0);
    // Noise makes the runs differ: the runs are not 50 copies of one.
    assert!(g1["robots"][0]["damage_j"].is_object());
    assert!(b1["damage_j"]["std"].as_f64().unwrap() > 0.0);

    // twin run holds barrier-free scenes to their verification.
    let (code, err) = run_code(&bad, &cache, &dir.join("rb"));
    assert_eq!(code, Some(2), "a failed scene ran without barriers");
    assert!(err.contains("failed verification"), "{err}");
    let (code, err) = run_code(&good, &cache, &dir.join("rg"));
    assert_eq!(code, Some(0), "{err}");
    // Editing the scene invalidates its verification.
    std::fs::write(&good, swap_scene(0.15) + "# edited\n").unwrap();
    let (code, err) = run_code(&good, &cache, &dir.join("re"));
    assert_eq!(code, Some(2));
    assert!(
        err.contains("no verification for its current content"),
        "{err}"
    );
}

#[test]
fn fewer_than_fifty_runs_do_not_certify() {
    let dir = scratch("verify-few");
    let cache = dir.join("cache");
    let good = dir.join("good.toml");
    std::fs::write(&good, swap_scene(0.15)).unwrap();
    let o = twin_env(
        &[
            "verify",
            good.to_str().unwrap(),
            "--runs",
            "5",
            "--out",
            dir.join("v").to_str().unwrap(),
        ],
        &[("TWIN_CACHE_DIR", cache.as_os_str())],
    );
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("MAY run without online barriers") && text.contains("at least 50 runs"),
        "{text}"
    );
    let (code, err) = run_code(&good, &cache, &dir.join("r"));
    assert_eq!(code, Some(2));
    assert!(err.contains("fewer than 50 runs"), "{err}");
}
