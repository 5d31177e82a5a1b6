//! `twin serve` with the Slurm executor against a real single-node Slurm
//! (tests/slurm_cluster.rs): verifications run as job arrays
//! (`twin verify --slurm`), runs as one-task jobs (`twin run --slurm`). A
//! scene follows the whole pipeline to `done` with the Slurm jobs' scripts,
//! logs and exit statuses among its files; a script that fails in
//! verification is rejected with its own error, as with the local executor
//! (it is not resubmitted: a failing script is an answer, not a lost task);
//! one that fails in its run is failed with its error; a cancelled run's job
//! leaves the cluster.
//!
//! Needs root and the Slurm packages (scripts/deps.sh); `TWIN_SKIP_SLURM=1`
//! skips it on purpose.

#[path = "../slurm_cluster.rs"]
mod slurm_cluster;

mod common;

use std::time::{Duration, Instant};

use common::*;
use slurm_cluster::Cluster;
use twin_tests::scratch;

/// The job names the cluster lists now (every state it still remembers).
fn listed(cluster: &Cluster, states: &str) -> Vec<String> {
    let o = cluster
        .cmd("squeue")
        .args([
            "--noheader",
            "--array",
            "--states",
            states,
            "--format=%j|%T",
        ])
        .output()
        .unwrap();
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

#[test]
fn the_service_verifies_and_runs_on_slurm() {
    let dir = scratch("serve-slurm");
    let Some(cluster) = Cluster::start(&dir.join("cluster")) else {
        return;
    };
    let s = TestServer::start_with_env(
        "serve-slurm-server",
        "workers = 1\nverifiers = 1\nvideo = false\n\
         [executor]\nkind = \"slurm\"\nshards = 2\npoll_secs = 0.3\n",
        vec![("SLURM_CONF".into(), cluster.conf.clone().into_os_string())],
    );
    let alice = s.client(&s.alice);

    let scene = submit(&alice, &scene_form(&tiny_scene(2, 3.0, true)));
    let crash = submit(
        &alice,
        &script_form("crash.py", &script("crash.py"), 3, 5.0, &[]),
    );
    let fails = submit(
        &alice,
        &script_form(
            "seeded_failure.py",
            &script("seeded_failure.py"),
            2,
            5.0,
            &[Part::text("seed", 4242)],
        ),
    );
    let endless = submit(
        &alice,
        &script_form(
            "seeded_failure.py",
            &script("seeded_failure.py"),
            2,
            900.0,
            &[Part::text("seed", 4243)],
        ),
    );

    // The scene: verified as an array of 2 tasks, run as a job of one.
    let v = wait_final(&s, &alice, &scene, 600);
    assert_eq!(v["state"], "done", "{v}\n{}", s.log());
    assert_eq!(
        path(&v),
        ["submitted", "verifying", "queued", "running", "done"]
    );
    let files: Vec<&str> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap())
        .collect();
    for f in [
        "verification/verification.json",
        "verification/shard-0-of-2.json",
        "verification/shard-1-of-2.json",
        "verification/twin-verify-tiny.sbatch",
        "verification/slurm/exit-0",
        "verification/slurm/exit-1",
        "result/twin-run-tiny.sbatch",
        "result/slurm/exit-0",
        "result/summary.json",
        "result/run.mcap",
        "result/run.rrd",
    ] {
        assert!(files.contains(&f), "no {f} among {files:?}");
    }
    assert!(
        files
            .iter()
            .any(|f| f.starts_with("result/slurm/twin-run-tiny-") && f.ends_with("_0.log")),
        "{files:?}"
    );
    let exp = s.data().join("experiments").join(&scene);
    let status = std::fs::read_to_string(exp.join("result/slurm/exit-0")).unwrap();
    assert_eq!(status.trim(), "0");
    assert_eq!(v["outcome"]["steps"], 90, "{v}");
    assert_eq!(v["verdict"]["runs"], 2, "{v}");
    let summary: serde_json::Value = serde_json::from_slice(
        &alice
            .get(&format!(
                "/api/experiments/{scene}/files/result/summary.json"
            ))
            .unwrap()
            .body,
    )
    .unwrap();
    assert_eq!(summary["steps"], 90);

    // A script that fails in verification: rejected with its own error, as
    // with the local executor, each shard submitted once.
    let v = wait_final(&s, &alice, &crash, 600);
    assert_eq!(v["state"], "rejected", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(reason.contains("ZeroDivisionError"), "{reason}");
    let sbatch_logs = std::fs::read_dir(
        s.data()
            .join("experiments")
            .join(&crash)
            .join("verification/slurm"),
    )
    .unwrap()
    .filter(|e| {
        e.as_ref()
            .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".log"))
    })
    .count();
    assert!(
        sbatch_logs <= 2,
        "a failing script was resubmitted ({sbatch_logs} task logs)"
    );

    // A script that fails in its run: failed, with its error.
    let v = wait_final(&s, &alice, &fails, 600);
    assert_eq!(v["state"], "failed", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("the script failed") && reason.contains("not where the script expected"),
        "{reason}"
    );

    // A run that goes on until cancelled: its job leaves the cluster.
    wait_state(&alice, &endless, "running", 600);
    let t = Instant::now();
    while !listed(&cluster, "RUNNING")
        .iter()
        .any(|l| l.starts_with("twin-run-seeded_failure|"))
    {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "the run's job never ran: {:?}",
            listed(&cluster, "all")
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let r = alice
        .post_json(
            &format!("/api/experiments/{endless}/cancel"),
            &serde_json::Value::Null,
            &[],
        )
        .unwrap();
    assert_eq!(r.status, 202, "{}", r.text());
    let v = wait_final(&s, &alice, &endless, 120);
    assert_eq!(v["state"], "cancelled", "{v}");
    let t = Instant::now();
    loop {
        let active: Vec<String> = listed(&cluster, "PENDING,RUNNING,COMPLETING");
        if active.is_empty() {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "jobs left on the cluster after the cancel: {active:?}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    drop(s);
    drop(cluster);
}
