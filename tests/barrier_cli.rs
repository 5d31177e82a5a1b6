//! `twin barrier`: one filter call over JSON, for users debugging a
//! controller.

use std::io::Write;
use std::process::{Command, Stdio};

use twin_tests::{root, twin_bin};

fn barrier(input: &str) -> (Option<i32>, String, String) {
    let mut child = Command::new(twin_bin())
        .current_dir(root())
        .arg("barrier")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run twin barrier");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn two_robots_head_on_are_slowed_and_far_ones_untouched() {
    // 0.16 m apart, closing at 0.2 m/s, D_s 0.15 m: h = 0.16^2 - 0.15^2 =
    // 0.0031, and the pair row -2 e^T u_0 + 2 e^T u_1 <= gamma h with
    // e = x_0 - x_1 = (-0.16, 0) reads 0.32 u_0x - 0.32 u_1x <= 0.031, which
    // the nominal commands (0.064) violate.
    let input = r#"{"profile": "paper", "dynamics": "single_integrator",
        "states": [[-0.08, 0.0], [0.08, 0.0], [1.0, 0.8]],
        "commands": [[0.1, 0.0], [-0.1, 0.0], [0.05, 0.0]],
        "safety_distance": 0.15, "gain": 10, "speed_limit": 0.2,
        "boundary": [-1.6, 1.6, -1.0, 1.0]}"#;
    let (code, out, err) = barrier(input);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    assert_eq!(v["status"], "solved");
    assert_eq!(v["modified"], serde_json::json!([true, true, false]));
    let c = v["commands"].as_array().unwrap();
    let (u0, u1) = (c[0][0].as_f64().unwrap(), c[1][0].as_f64().unwrap());
    // The closest commands meeting the row with equality, both giving way
    // equally: 0.64 u = 0.031, u = 0.0484375 m/s.
    assert!(
        (u0 - 0.0484375).abs() < 1e-6 && (u1 + 0.0484375).abs() < 1e-6,
        "{u0} {u1}"
    );
    assert_eq!(c[0][1].as_f64(), Some(0.0));
    assert_eq!(
        v["active_constraints"].as_array().map(Vec::len),
        Some(1),
        "{v}"
    );
    // By symmetry both give way equally; the third robot is unchanged, exactly.
    assert!((u0 + u1).abs() < 1e-6);
    assert_eq!(c[2], serde_json::json!([0.05, 0.0]));
    assert!(v["solve_time_s"].as_f64().unwrap() >= 0.0);
}

#[test]
fn unicycles_keep_their_shape() {
    let input = r#"{"profile": "rps", "dynamics": "unicycle",
        "states": [[0.0, 0.0, 0.0], [0.5, 0.5, 1.0]], "commands": [[0.1, 0.2], [0.0, 0.0]],
        "safety_distance": 0.15, "gain": 100, "speed_limit": 0.2, "projection_distance": 0.05,
        "mode": "decentralized"}"#;
    let (code, out, err) = barrier(input);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["commands"].as_array().unwrap().len(), 2);
    assert_eq!(v["commands"][0].as_array().unwrap().len(), 2);
}

#[test]
fn malformed_input_is_exit_code_2_with_a_clear_error() {
    for (input, words) in [
        ("not json", "twin barrier"),
        (r#"{"profile": "paper"}"#, "missing field"),
        (
            r#"{"profile": "fast", "dynamics": "unicycle", "states": [], "commands": [], "safety_distance": 0.1, "gain": 1, "speed_limit": 0.1}"#,
            "unknown variant",
        ),
        (
            r#"{"profile": "paper", "dynamics": "unicycle", "states": [[0, 0]], "commands": [[0, 0]], "safety_distance": 0.1, "gain": 1, "speed_limit": 0.1}"#,
            "states[0]",
        ),
    ] {
        let (code, out, err) = barrier(input);
        assert_eq!(code, Some(2), "{input}: {out}");
        assert!(out.is_empty());
        assert!(err.contains(words), "{input}: {err}");
    }
}
