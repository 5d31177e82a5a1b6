//! `twin calibrate` and `twin gap` on real runs' MCAP logs: calibration
//! recovers the gap the twin simulated from a 30,000-sample run of the
//! waypoint scene with camera and velocity noise on; the trajectory error
//! is 0 for identical runs and the offset for a run shifted by it.

use std::path::{Path, PathBuf};

use serde_json::Value;
use twin_tests::{root, scratch, twin, twin_ok};

const GAP: [f64; 3] = [0.8645, 0.8119, 0.4640];

/// `scenes/waypoints.toml` driven round its track for 1000 s (30,000
/// steps), with the scene's default noise but no per-run gap noise, so the
/// gap it simulates is exactly [`GAP`].
fn calibration_scene(dir: &Path) -> PathBuf {
    let base = std::fs::read_to_string(root().join("scenes/waypoints.toml")).unwrap();
    let mut text = base
        .replace("duration_s = 50.0", "duration_s = 1000.0")
        .replace(
            "max_speed_mps = 0.15",
            "max_speed_mps = 0.15\nrepeat = true",
        );
    assert_ne!(text, base);
    text.push_str(&format!(
        "\n[model]\ngap = [{}, {}, {}]\n\n[noise]\nenabled = true\ngap_std = [0.0, 0.0, 0.0]\n",
        GAP[0], GAP[1], GAP[2]
    ));
    let path = dir.join("calibration.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(scene: &Path, out: &Path, seed: &str) -> PathBuf {
    let _summary = twin_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ]);
    out.join("run.mcap")
}

fn json(args: &[&str]) -> Value {
    let text = twin_ok(args);
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn triple(v: &Value) -> [f64; 3] {
    let a: Vec<f64> = v
        .as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    [a[0], a[1], a[2]]
}

#[test]
fn calibrate_recovers_the_simulated_gap_within_one_percent() {
    let dir = scratch("calibrate");
    let log = run(&calibration_scene(&dir), &dir.join("run"), "11");
    let v = json(&["calibrate", log.to_str().unwrap(), "--json"]);
    let pooled = &v["pooled"];
    assert_eq!(pooled["samples"], 29_999, "{v}");
    assert_eq!(triple(&v["model_gap"]), GAP);
    let iv = triple(&pooled["alpha_iv"]);
    let ls = triple(&pooled["alpha"]);
    for i in 0..3 {
        assert!(
            (iv[i] / GAP[i] - 1.0).abs() < 0.01,
            "alpha_{}: {} vs {} (IV {iv:?}, LS {ls:?})",
            i + 1,
            iv[i],
            GAP[i]
        );
        // The paper's least squares is reported too, and close on alpha_1,2.
        assert!((ls[i] / GAP[i] - 1.0).abs() < 0.05, "LS {ls:?}");
    }
    // Residuals: what the camera noise leaves (2 mm over 1/30 s ~ 0.085 m/s).
    let rms = triple(&pooled["residual_rms"]);
    assert!(rms[0] > 0.05 && rms[0] < 0.15, "{rms:?}");
    // The text report ends with a line a scene can use.
    let text = twin_ok(&["calibrate", log.to_str().unwrap()]);
    let line = text.lines().last().unwrap();
    assert!(line.starts_with("gap = ["), "{text}");
    let scene_line = format!("[model]\n{line}\n");
    let parsed: toml::Table = toml::from_str(&scene_line).unwrap();
    let gap: Vec<f64> = parsed["model"]["gap"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect();
    for i in 0..3 {
        assert!((gap[i] - iv[i]).abs() < 1e-4, "{gap:?} vs {iv:?}");
    }
}

/// One robot driving straight up the arena at `x`.
fn line_scene(dir: &Path, x: f64) -> PathBuf {
    let text = format!(
        "name = \"line\"\nduration_s = 12.0\nseed = 3\n\n[[robots]]\nid = 0\npose = [{x}, -0.7, {}]\n\n[controller.waypoints]\nwaypoints = [[{x}, 0.7]]\n",
        std::f64::consts::FRAC_PI_2
    );
    let path = dir.join(format!("line_{x}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn gap_is_zero_for_identical_runs_and_the_offset_for_a_shifted_one() {
    let dir = scratch("gap");
    let a = run(&line_scene(&dir, 0.0), &dir.join("a"), "3");
    let again = run(&line_scene(&dir, 0.0), &dir.join("again"), "3");
    let shifted = run(&line_scene(&dir, 0.1), &dir.join("shifted"), "3");
    let same = json(&[
        "gap",
        a.to_str().unwrap(),
        again.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(same["mean_m"].as_f64(), Some(0.0), "{same}");
    let v = json(&[
        "gap",
        a.to_str().unwrap(),
        shifted.to_str().unwrap(),
        "--json",
    ]);
    let e = v["mean_m"].as_f64().unwrap();
    assert!((e - 0.1).abs() < 1e-4, "E = {e} for a 0.1 m shift: {v}");
    assert_eq!(v["robots"][0]["id"], 0);
    let text = twin_ok(&["gap", a.to_str().unwrap(), shifted.to_str().unwrap()]);
    assert!(
        text.contains("mean 0.1000") || text.contains("mean 0.0999"),
        "{text}"
    );
}

#[test]
fn not_a_log_is_an_input_error() {
    let dir = scratch("gap-bad");
    let scene = line_scene(&dir, 0.0);
    for args in [
        vec!["calibrate", scene.to_str().unwrap()],
        vec!["gap", scene.to_str().unwrap(), scene.to_str().unwrap()],
    ] {
        let out = twin(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(scene.to_str().unwrap()) && err.contains("not an MCAP file"),
            "{err}"
        );
    }
}
