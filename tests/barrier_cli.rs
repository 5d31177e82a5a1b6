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
    let input = r#"{"profile": "paper", "dynamics": "single_integrator",
        "states": [[-0.1, 0.0], [0.1, 0.0], [1.0, 0.8]],
        "commands": [[0.1, 0.0], [-0.1, 0.0], [0.05, 0.0]],
        "safety_distance": 0.15, "gain": 10, "speed_limit": 0.2,
        "boundary": [-1.6, 1.6, -1.0, 1.0]}"#;
    let (code, out, err) = barrier(input);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    assert_eq!(v["status"], "solved");
    assert_eq!(v["modified"], serde_json::json!([true, true, false]));
    let c = v["commands"].as_array().unwrap();
    // Row: 2 (x_i - x_j)(u_j - u_i) <= gamma h  =>  0.4 (u_1x - u_0x) >= -10 * (0.04 - 0.0225)
    // closing speed at most 0.4375 m/s... here 0.2 m/s closing is allowed? h = 0.0175:
    // -2 (x0 - x1) . u0 + 2 (x0 - x1) . u1 <= gamma h  ->  0.4 u0x - 0.4 u1x <= 0.175.
    let (u0, u1) = (c[0][0].as_f64().unwrap(), c[1][0].as_f64().unwrap());
    assert!(0.4 * u0 - 0.4 * u1 <= 0.175 + 1e-6, "{u0} {u1}");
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
