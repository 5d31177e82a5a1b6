//! Crash safety of `twin serve`: killed with SIGKILL in the middle of a run,
//! it loses nothing. The database passes an integrity check (by Python's
//! own sqlite3), the run's processes died with the server, a finished
//! experiment's files are untouched, and on restart the interrupted run is
//! queued again at its place (with the reason in its history) and runs to
//! done. A stop (SIGTERM) puts a run back in the queue at once.

#[path = "common.rs"]
mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::*;
use serde_json::Value;

/// Path -> content of every file of experiment `id` in the store.
fn stored(s: &TestServer, id: &str) -> BTreeMap<String, Vec<u8>> {
    let dir = s.data().join("experiments").join(id);
    tree(&dir)
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(dir.join(&p)).unwrap();
            (p, bytes)
        })
        .collect()
}

fn twin_processes_of(id: &str) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(id) {
                out.push(cmd);
            }
        }
    }
    out
}

/// A script whose run lasts a while (it steps on until its declared
/// duration, 1.5 x 40 s of steps, and its video takes long to render).
fn long_run() -> Vec<Part> {
    script_form(
        "seeded_failure.py",
        &script("seeded_failure.py"),
        2,
        40.0,
        &[Part::text("seed", 4243)],
    )
}

#[test]
fn a_kill_mid_run_loses_nothing() {
    let mut s = TestServer::start(
        "serve-crash",
        "workers = 1\nverifiers = 1\nmax_attempts = 3\n",
    );
    let alice = s.client(&s.alice);
    let finished = submit(&alice, &scene_form(&tiny_scene(2, 2.0, true)));
    assert_eq!(wait_final(&s, &alice, &finished, 600)["state"], "done");
    let finished_files = stored(&s, &finished);
    assert!(
        finished_files.contains_key("result/run.mp4"),
        "{:?}",
        finished_files.keys()
    );

    let victim = submit(&alice, &long_run());
    let waiting = submit(&alice, &scene_form(&tiny_scene(1, 1.0, true)));
    wait_state(&alice, &victim, "running", 600);
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        !twin_processes_of(&victim).is_empty(),
        "the run is under way"
    );
    s.process.kill9();

    // The run's processes died with the server.
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(twin_processes_of(&victim), Vec::<String>::new());
    // The database is sound, read by another SQLite.
    let db = s.data().join("twin-serve.sqlite");
    assert_eq!(integrity_check(&db), "ok");
    let state = py(&[
        "-c".as_ref(),
        "import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); print(c.execute('select state from experiments where id = ?', (sys.argv[2],)).fetchone()[0])".as_ref(),
        db.as_os_str(),
        victim.as_ref(),
    ]);
    assert_eq!(state.trim(), "running", "it was running when killed");
    // The half-written attempt is there, not in place.
    assert!(
        s.data()
            .join("experiments")
            .join(&victim)
            .join("work")
            .exists()
    );
    assert!(
        !s.data()
            .join("experiments")
            .join(&victim)
            .join("result")
            .exists()
    );

    s.restart();
    let alice = s.client(&s.alice);
    let v = alice
        .get(&format!("/api/experiments/{victim}"))
        .unwrap()
        .json();
    assert_ne!(v["state"], "failed", "{v}");
    let t = v["transitions"].as_array().unwrap();
    let back = t
        .iter()
        .find(|t| t["from"] == "running" && t["to"] == "queued")
        .unwrap_or_else(|| panic!("no running -> queued: {t:?}"));
    assert!(
        back["reason"]
            .as_str()
            .unwrap()
            .contains("the server stopped"),
        "{back}"
    );
    // It kept its place: it runs before the one that waited behind it.
    let again = wait_state(&alice, &victim, "running", 120);
    assert_eq!(again["attempts"], 2, "{again}");
    assert_ne!(
        alice
            .get(&format!("/api/experiments/{waiting}"))
            .unwrap()
            .json()["state"],
        "running"
    );
    // Finished results were not touched by the crash or the restart.
    assert_eq!(stored(&s, &finished), finished_files);
    assert_eq!(integrity_check(&db), "ok");

    // A stop (SIGTERM) puts the run back in the queue before exiting.
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(s.process.stop(), Some(0));
    assert_eq!(twin_processes_of(&victim), Vec::<String>::new());
    s.restart();
    let alice = s.client(&s.alice);
    let v = alice
        .get(&format!("/api/experiments/{victim}"))
        .unwrap()
        .json();
    let last_back = v["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .rev()
        .find(|t| t["to"] == "queued")
        .cloned()
        .unwrap_or(Value::Null);
    assert!(
        last_back["reason"]
            .as_str()
            .is_some_and(|r| r.contains("server stopped")),
        "{}",
        v["transitions"]
    );
    // Everything reaches a final state; the one that waited ran.
    let v = wait_final(&s, &alice, &victim, 900);
    assert!(
        ["done", "failed"].contains(&v["state"].as_str().unwrap()),
        "{v}"
    );
    assert_eq!(v["attempts"], 3, "{v}");
    assert_eq!(wait_final(&s, &alice, &waiting, 600)["state"], "done");
    assert_eq!(stored(&s, &finished), finished_files);
}
