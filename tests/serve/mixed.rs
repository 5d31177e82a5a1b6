//! `twin serve` with robots: a service whose config names an hwbridge config
//! (here the emulated one: gritsbot-emu robots over real UDP on loopback)
//! runs a scene with robots of kind `physical` as a mixed experiment, through
//! the bridge; the same scene is refused by a service without robots.

mod common;

use common::*;
use twin_tests::root;

/// The bundled mixed scene (3 physical robots, 7 virtual), shortened.
fn mixed_scene(duration_s: f64) -> String {
    std::fs::read_to_string(root().join("hwbridge/config/swap10_mixed.toml"))
        .unwrap()
        .replace("duration_s = 30.0", &format!("duration_s = {duration_s}"))
}

#[test]
fn a_mixed_scene_runs_through_the_bridge_and_a_service_without_robots_refuses_it() {
    let bridge = root().join("hwbridge/config/emulated.toml");
    let s = TestServer::start(
        "serve-mixed",
        &format!(
            "video = false\nbridge = {:?}\n",
            bridge.display().to_string()
        ),
    );
    let alice = s.client(&s.alice);
    let form = vec![Part::file(
        "scene",
        "swap10_mixed.toml",
        mixed_scene(8.0).into_bytes(),
    )];
    let id = submit(&alice, &form);
    let v = wait_final(&s, &alice, &id, 600);
    assert_eq!(v["state"], "done", "{v}\n{}", s.log());
    assert_eq!(v["settings"]["mixed"], true, "{v}");
    // The bridge's report is among the results: every physical robot
    // registered and was commanded.
    let r = alice
        .get(&format!("/api/experiments/{id}/files/result/bridge.json"))
        .unwrap();
    assert_eq!(r.status, 200, "{}", r.text());
    let b = r.json();
    let links = b["report"]["robots"].as_array().unwrap();
    let ids: Vec<u64> = links.iter().map(|r| r["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [0, 3, 6]);
    for l in links {
        assert_eq!(l["link"]["registrations"], 1, "{l}");
        assert!(l["link"]["commands_sent"].as_u64().unwrap() >= 200, "{l}");
    }
    let summary = alice
        .get(&format!("/api/experiments/{id}/files/result/summary.json"))
        .unwrap()
        .json();
    let kinds: Vec<&str> = summary["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["kind"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds.iter().filter(|k| **k == "physical").count(),
        3,
        "{kinds:?}"
    );
    assert_eq!(summary["steps"], 240);
    drop(s);

    // No robots: refused at submission, naming why.
    let s = TestServer::start("serve-mixed-none", "video = false\n");
    let alice = s.client(&s.alice);
    let r = alice.submit(&form).unwrap();
    assert_eq!(r.status, 400, "{}", r.text());
    assert!(r.text().contains("physical"), "{}", r.text());
}

/// A small mixed experiment next to the charger slots: robots 0 and 1
/// physical, 2 virtual, 3 s of slow arcs.
const CYCLE_SCENE: &str = r#"
name = "mixed_cycle"
duration_s = 3.0
seed = 4
[safety]
enabled = true
safety_distance_m = 0.15
[[robots]]
id = 0
kind = "physical"
pose = [-1.208, -0.45, 1.5708]
[[robots]]
id = 1
kind = "physical"
pose = [-1.208, 0.45, -1.5708]
[[robots]]
id = 2
pose = [-0.906, -0.45, 1.5708]
[controller.constant]
commands = [[0.04, 0.3], [0.04, -0.3], [0.04, 0.3]]
"#;

#[test]
fn a_service_running_maintenance_cycles_docks_physical_and_virtual_robots_again() {
    let bridge = root().join("hwbridge/config/emulated.toml");
    let s = TestServer::start(
        "serve-cycle",
        &format!(
            "video = false\ncycle = true\nbridge = {:?}\n",
            bridge.display().to_string()
        ),
    );
    let alice = s.client(&s.alice);
    let form = vec![Part::file(
        "scene",
        "mixed_cycle.toml",
        CYCLE_SCENE.as_bytes().to_vec(),
    )];
    let id = submit(&alice, &form);
    let v = wait_final(&s, &alice, &id, 600);
    assert_eq!(v["state"], "done", "{v}\n{}", s.log());
    let file = |name: &str| {
        let r = alice
            .get(&format!("/api/experiments/{id}/files/result/{name}"))
            .unwrap();
        assert_eq!(r.status, 200, "{name}: {}", r.text());
        r.json()
    };
    // Every robot left its pad, ran, and docked on a pad again.
    let cycle = file("cycle.json");
    assert_eq!(cycle["drive_in_done"], true, "{cycle}");
    let robots = cycle["robots"].as_array().unwrap();
    let kinds: Vec<&str> = robots.iter().map(|r| r["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["physical", "physical", "virtual"]);
    for r in robots {
        assert_eq!(r["outcome"]["outcome"], "docked", "{r}");
    }
    // The physical robots said so themselves: a charger word at boot on
    // their pads and another after docking; now their charger runs.
    let b = file("bridge.json");
    for l in b["report"]["robots"].as_array().unwrap() {
        assert!(l["link"]["statuses"].as_u64().unwrap() >= 2, "{l}");
        let charger = l["link"]["charger"].as_str().unwrap();
        assert!(["charging", "charged"].contains(&charger), "{l}");
    }
    let summary = file("summary.json");
    assert_eq!(summary["damage_j"], 0.0, "{summary}");
}
