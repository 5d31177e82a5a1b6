//! `twin serve` under load on loopback (a smaller run of the load bench,
//! `cargo bench -p twin-serve --bench load`): 40 submissions from 8
//! concurrent clients all reach a final state, none lost and none run
//! twice, each through every state once, and the run queue is served first
//! come, first served.

#[path = "common.rs"]
mod common;

use std::collections::BTreeSet;
use std::time::Duration;

use common::*;
use twin_serve::client::{LoadOptions, Op, add_user, load};
use twin_tests::twin_bin;

#[test]
fn forty_submissions_from_eight_clients_all_finish_once() {
    let s = TestServer::start(
        "serve-load",
        "workers = 2\nverifiers = 2\nvideo = false\nrrd = false\n[limits]\nsubmission_burst = 100\nsubmissions_per_minute = 6000\n",
    );
    let tokens: Vec<String> = (0..8)
        .map(|i| add_user(&twin_bin(), &s.config, &format!("client{i}"), false).unwrap())
        .collect();
    let options = LoadOptions {
        submissions: 40,
        clients: 8,
        parts: scene_form(&tiny_scene(1, 0.5, true)),
        poll_interval: Duration::from_millis(200),
        timeout: Duration::from_secs(900),
    };
    let report = load(&s.process.url, &tokens, &options);
    assert_eq!(report.errors, Vec::<String>::new(), "{}", s.log());
    assert_eq!(report.ids.len(), 40);
    let unique: BTreeSet<&String> = report.ids.iter().collect();
    assert_eq!(unique.len(), 40, "an id given twice");
    assert!(
        report.states.values().all(|st| st == "done"),
        "{:?}",
        report.states
    );
    assert!(
        report
            .requests
            .iter()
            .all(|(_, status, _)| *status == 200 || *status == 201)
    );
    assert_eq!(report.count(Some(Op::Submit)), 40);

    // The service has exactly these, each through every state once.
    let root = s.client(&s.root);
    let all = root.get("/api/experiments?limit=1000").unwrap().json();
    let listed: BTreeSet<String> = all["experiments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(listed, report.ids.iter().cloned().collect::<BTreeSet<_>>());
    let mut queued_then_running = Vec::new();
    for id in &report.ids {
        let v = root.get(&format!("/api/experiments/{id}")).unwrap().json();
        assert_eq!(
            path(&v),
            ["submitted", "verifying", "queued", "running", "done"],
            "{id}"
        );
        assert_eq!(v["attempts"], 1);
        let at = |state: &str| {
            v["transitions"]
                .as_array()
                .unwrap()
                .iter()
                .find(|t| t["to"] == state)
                .unwrap()["at"]
                .as_str()
                .unwrap()
                .to_string()
        };
        queued_then_running.push((at("queued"), at("running")));
    }
    // First come, first served: runs start in the order they were queued.
    queued_then_running.sort();
    let starts: Vec<&String> = queued_then_running.iter().map(|(_, r)| r).collect();
    assert!(
        starts.windows(2).all(|w| w[0] <= w[1]),
        "{queued_then_running:?}"
    );
    assert_eq!(integrity_check(&s.data().join("twin-serve.sqlite")), "ok");
}
