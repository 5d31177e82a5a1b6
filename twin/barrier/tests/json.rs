//! The `twin barrier` JSON format, through `run_json`.

use serde_json::{Value, json};
use twin_barrier::{JsonError, run_json};

fn call(req: Value) -> Result<Value, JsonError> {
    run_json(&req.to_string()).map(|s| serde_json::from_str(&s).unwrap())
}

#[test]
fn head_on_pair_round_trip() {
    let out = call(json!({
        "profile": "paper", "dynamics": "single_integrator",
        "states": [[-0.1, 0.0], [0.1, 0.0], [3.0, 0.0]],
        "commands": [[0.5, 0.0], [-0.5, 0.0], [0.1, 0.2]],
        "safety_distance": 0.08, "gain": 10.0, "speed_limit": 1.0
    }))
    .unwrap();
    assert_eq!(out["status"], "solved");
    assert_eq!(out["modified"], json!([true, true, false]));
    let ux = out["commands"][0][0].as_f64().unwrap();
    assert!((ux - 0.42).abs() < 1e-7, "{out}");
    assert_eq!(out["commands"][2], json!([0.1, 0.2]));
    assert_eq!(
        out["active_constraints"][0],
        json!({"kind": "pair", "i": 0, "j": 1})
    );
    assert!(out["solve_time_s"].as_f64().unwrap() >= 0.0);
    assert_eq!(out["braked"], json!([null, null, null]));
}

#[test]
fn unicycle_decentralized_with_boundary_and_obstacles() {
    let out = call(json!({
        "profile": "rps", "dynamics": "unicycle", "mode": "decentralized",
        "states": [[0.0, 0.0, 0.0], [1.55, 0.0, 0.0]],
        "commands": [[0.1, 0.0], [0.2, 0.0]],
        "safety_distance": 0.12, "gain": 150.0, "speed_limit": 0.2,
        "boundary": [-1.6, 1.6, -1.0, 1.0], "projection_distance": 0.03,
        "obstacles": [{"point": [0.5, 0.5], "radius": 0.05}, {"segment": [[-1.0, -0.5], [1.0, -0.5]]}]
    }))
    .unwrap();
    assert_eq!(out["status"], "solved");
    // Robot 1 faces the x_max wall 5 cm away: it is slowed.
    assert_eq!(out["modified"], json!([false, true]));
    assert!(out["commands"][1][0].as_f64().unwrap() < 0.2);
}

#[test]
fn malformed_input_names_the_field() {
    let base = json!({
        "profile": "paper", "dynamics": "unicycle",
        "states": [[0.0, 0.0, 0.0]], "commands": [[0.1, 0.0]],
        "safety_distance": 0.08, "gain": 10.0, "speed_limit": 0.1
    });
    let with = |k: &str, v: Value| {
        let mut r = base.clone();
        r[k] = v;
        r
    };
    let msg = |r: Value| call(r).unwrap_err().to_string();
    assert!(call(base.clone()).is_ok());
    assert!(
        run_json("{not json")
            .unwrap_err()
            .to_string()
            .starts_with("invalid request")
    );
    assert!(msg(with("profile", json!("matlab"))).contains("unknown variant `matlab`"));
    assert!(msg(with("states", json!([[0.0, 0.0]]))).contains("states[0]"));
    assert!(msg(with("commands", json!([]))).contains("`commands`"));
    assert!(msg(with("gain", json!(-1.0))).contains("`gain`: must be positive"));
    assert!(msg(with("speed_limt", json!(1.0))).contains("unknown field `speed_limt`"));
    assert!(msg(with("boundary", json!([1.0, -1.0, -1.0, 1.0]))).contains("`boundary`"));
    let mut no_gain = base.clone();
    no_gain.as_object_mut().unwrap().remove("gain");
    assert!(msg(no_gain).contains("missing field `gain`"));
    let mut si = with("dynamics", json!("single_integrator"));
    si["projection_distance"] = json!(0.05);
    assert!(msg(si).contains("`projection_distance`: only applies"));
    let obstacles = json!([{"point": [0.0, 1.0], "segment": [[0.0, 0.0], [1.0, 0.0]]}]);
    assert!(msg(with("obstacles", obstacles)).contains("`obstacles[0]`"));
}
