//! `twin serve` end to end, over real HTTP against the real binary and a
//! real SQLite file: a script (with an extra file) and a scene submitted,
//! followed to done, every result downloaded and read by its own reader
//! (the Python `mcap` package, `rerun rrd verify`, ffprobe, numpy, Python's
//! zipfile); an experiment rejected by its verification (barriers off
//! requested, collisions), scripts that fail in verification and in the
//! run, and a cancel of a running experiment.

#[path = "common.rs"]
mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use common::*;
use serde_json::Value;
use twin_tests::root;

/// Downloads every file `v` lists into `into` and returns path -> bytes.
fn download_all(c: &Client, v: &Value, into: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for f in v["files"].as_array().unwrap() {
        let path = f["path"].as_str().unwrap();
        let r = c.get(f["url"].as_str().unwrap()).unwrap();
        assert_eq!(r.status, 200, "{path}: {}", r.text());
        assert_eq!(r.body.len() as u64, f["bytes"].as_u64().unwrap(), "{path}");
        let local = into.join(path);
        std::fs::create_dir_all(local.parent().unwrap()).unwrap();
        std::fs::write(&local, &r.body).unwrap();
        out.insert(path.to_string(), r.body);
    }
    out
}

fn ffprobe(mp4: &Path) -> Value {
    let o = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-print_format",
            "json",
            "-show_streams",
            "-show_format",
        ])
        .arg(mp4)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "ffprobe: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn mcap_check(log: &Path) -> Value {
    let text = py(&[
        root().join("tests/py/mcap_check.py").as_os_str(),
        log.as_os_str(),
        (1.0f64 / 30.0).to_string().as_ref(),
    ]);
    serde_json::from_str(text.lines().last().unwrap()).unwrap()
}

/// Every result of a done experiment, read back by its own reader.
fn check_results(c: &Client, v: &Value, local: &Path) {
    let files = download_all(c, v, local);
    for needed in [
        "settings.json",
        "verification/verification.json",
        "verification/verdict.json",
        "verification/verify.log",
        "result/summary.json",
        "result/run.mcap",
        "result/run.rrd",
        "result/run.mp4",
        "result/run.log",
    ] {
        assert!(
            files.contains_key(needed),
            "{needed} missing: {:?}",
            files.keys()
        );
    }
    let settings: Value = serde_json::from_slice(&files["settings.json"]).unwrap();
    assert_eq!(settings, v["settings"]);
    let verification: Value =
        serde_json::from_slice(&files["verification/verification.json"]).unwrap();
    assert_eq!(verification["runs"], 2);
    let verdict: Value = serde_json::from_slice(&files["verification/verdict.json"]).unwrap();
    assert_eq!(verdict, v["verdict"]);
    assert_eq!(verdict["accepted"], true);
    let summary: Value = serde_json::from_slice(&files["result/summary.json"]).unwrap();
    // The page's digest is the summary's.
    let o = &v["outcome"];
    for k in ["damage_j", "safety_score", "steps", "checks"] {
        assert_eq!(o[k], summary[k], "{k}");
    }
    assert_eq!(
        o["robots"].as_array().unwrap().len(),
        summary["robots"].as_array().unwrap().len()
    );
    // The MCAP log, by the Python mcap reader: whole, decodable, one
    // command message per step.
    let m = mcap_check(&local.join("result/run.mcap"));
    assert_eq!(m["profile"], "twin");
    assert_eq!(m["stopped"], Value::Null, "{m}");
    assert_eq!(m["problems"], serde_json::json!([]), "{m}");
    assert_eq!(
        m["channels"]["/twin/commands"]["count"], summary["steps"],
        "{m}"
    );
    twin_tests::rrd_verify(&local.join("result/run.rrd"));
    let p = ffprobe(&local.join("result/run.mp4"));
    assert_eq!(p["streams"][0]["codec_name"], "h264", "{p}");
    let secs: f64 = p["format"]["duration"].as_str().unwrap().parse().unwrap();
    let sim = summary["sim_time_s"].as_f64().unwrap();
    assert!((secs - sim).abs() < 0.5, "video {secs} s, run {sim} s");
    // The archive holds every file, byte for byte (Python's zipfile).
    let zip = c.get(v["links"]["archive"].as_str().unwrap()).unwrap();
    assert_eq!(zip.status, 200);
    assert_eq!(zip.header("content-type"), Some("application/zip"));
    let zip_path = local.join("archive.zip");
    std::fs::write(&zip_path, &zip.body).unwrap();
    let listed: Value = serde_json::from_str(&py(&[
        "-c".as_ref(),
        "import zipfile, hashlib, json, sys\n\
         z = zipfile.ZipFile(sys.argv[1]); assert z.testzip() is None\n\
         print(json.dumps({n: hashlib.sha256(z.read(n)).hexdigest() for n in z.namelist()}))"
            .as_ref(),
        zip_path.as_os_str(),
    ]))
    .unwrap();
    let id = v["id"].as_str().unwrap();
    assert_eq!(listed.as_object().unwrap().len(), files.len());
    for (path, bytes) in &files {
        let want = py(&[
            "-c".as_ref(),
            "import hashlib, sys; print(hashlib.sha256(open(sys.argv[1], 'rb').read()).hexdigest())".as_ref(),
            local.join(path).as_os_str(),
        ]);
        assert_eq!(
            listed[format!("{id}/{path}")].as_str(),
            Some(want.trim()),
            "{path} ({} bytes)",
            bytes.len()
        );
    }
    // The video plays from any point: ranges are served.
    let r = c
        .get_with(
            &format!("/api/experiments/{id}/files/result/run.mp4"),
            &[("Range", "bytes=100-199")],
        )
        .unwrap();
    assert_eq!(r.status, 206);
    assert_eq!(r.body, files["result/run.mp4"][100..200]);
    assert_eq!(
        path(v),
        ["submitted", "verifying", "queued", "running", "done"],
        "{}",
        v["transitions"]
    );
    let at: Vec<&str> = v["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["at"].as_str().unwrap())
        .collect();
    assert!(at.windows(2).all(|w| w[0] <= w[1]), "{at:?}");
}

#[test]
fn a_script_and_a_scene_run_to_done_and_every_result_reads_back() {
    let s = TestServer::start("serve-e2e", "workers = 1\nverifiers = 2\n");
    let alice = s.client(&s.alice);
    let goals = script("serve_goals.csv");
    let script_id = submit(
        &alice,
        &script_form(
            "serve_experiment.py",
            &script("serve_experiment.py"),
            3,
            10.0,
            &[
                Part::file("files", "goals.csv", goals.clone()),
                Part::text("name", "goals from a file"),
            ],
        ),
    );
    let scene_id = submit(&alice, &scene_form(&tiny_scene(2, 3.0, true)));
    // The scene's event stream: from its state now to done, then it ends.
    let events = {
        let c = alice.clone();
        let id = scene_id.clone();
        std::thread::spawn(move || c.get(&format!("/api/experiments/{id}/events")).unwrap())
    };
    let v = wait_final(&s, &alice, &script_id, 600);
    assert_eq!(v["state"], "done", "{v}\n{}", s.log());
    assert_eq!(v["name"], "goals from a file");
    assert_eq!(v["settings"]["files"], serde_json::json!(["goals.csv"]));
    let local = s.dir.join("downloads-script");
    check_results(&alice, &v, &local);
    assert_eq!(
        std::fs::read(local.join("upload/goals.csv")).unwrap(),
        goals
    );
    assert!(
        std::fs::read_to_string(local.join("result/log.txt"))
            .unwrap()
            .contains("saved 150 poses"),
        "the script's output is its log"
    );
    let shape = py(&[
        "-c".as_ref(),
        "import numpy, sys; print(numpy.load(sys.argv[1]).shape)".as_ref(),
        local.join("result/data/poses.npy").as_os_str(),
    ]);
    assert_eq!(shape.trim(), "(150, 3, 3)");
    assert_eq!(v["outcome"]["script"]["iterations"], 150);

    let v = wait_final(&s, &alice, &scene_id, 600);
    assert_eq!(v["state"], "done", "{v}");
    check_results(&alice, &v, &s.dir.join("downloads-scene"));
    let stream = events.join().unwrap();
    assert_eq!(stream.status, 200);
    assert!(
        stream
            .header("content-type")
            .unwrap()
            .starts_with("text/event-stream")
    );
    let states: Vec<String> = stream
        .text()
        .lines()
        .filter_map(|l| l.strip_prefix("data: "))
        .map(|d| {
            serde_json::from_str::<Value>(d).unwrap()["state"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(
        states.last().map(String::as_str),
        Some("done"),
        "{states:?}"
    );
    let order = ["submitted", "verifying", "queued", "running", "done"];
    let ranks: Vec<usize> = states
        .iter()
        .map(|s| order.iter().position(|o| o == s).unwrap())
        .collect();
    assert!(ranks.windows(2).all(|w| w[0] < w[1]), "{states:?}");
}

#[test]
fn rejected_failed_and_cancelled_experiments_say_why() {
    let s = TestServer::start("serve-refusals", "workers = 1\nverifiers = 1\n");
    let bob = s.client(&s.bob);
    // Barriers off requested, and the robots collide: the verification (50
    // runs, the testbed's minimum for a bypass) says no.
    let collide = submit(
        &bob,
        &script_form(
            "collide.py",
            &script("collide.py"),
            2,
            5.0,
            &[Part::text("barriers", "off")],
        ),
    );
    // Fails in verification as it would in the testbed's simulator.
    let crash = submit(
        &bob,
        &script_form("crash.py", &script("crash.py"), 3, 5.0, &[]),
    );
    // Passes verification, fails in the run.
    let fails = submit(
        &bob,
        &script_form(
            "seeded_failure.py",
            &script("seeded_failure.py"),
            2,
            5.0,
            &[Part::text("seed", 4242)],
        ),
    );
    // Passes verification, runs on until cancelled.
    let endless = submit(
        &bob,
        &script_form(
            "seeded_failure.py",
            &script("seeded_failure.py"),
            2,
            900.0,
            &[Part::text("seed", 4243)],
        ),
    );

    let v = wait_final(&s, &bob, &collide, 900);
    assert_eq!(v["state"], "rejected", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(reason.contains("without online barriers"), "{reason}");
    assert!(
        reason.contains("E[S]") || reason.contains("s_i"),
        "{reason}"
    );
    assert_eq!(v["verdict"]["runs"], 50);
    assert_eq!(v["verdict"]["may_run_without_barriers"], false);
    assert_eq!(v["verdict"]["accepted"], false);
    assert_eq!(path(&v), ["submitted", "verifying", "rejected"]);
    let paths: Vec<&str> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap())
        .collect();
    assert!(
        paths.contains(&"verification/verification.json"),
        "{paths:?}"
    );
    assert!(
        !paths.iter().any(|p| p.starts_with("result/")),
        "a rejected experiment never ran: {paths:?}"
    );
    // The world it asked for: the testbed's, without online barriers.
    let world = std::fs::read_to_string(
        s.data()
            .join("experiments")
            .join(&collide)
            .join("world.toml"),
    )
    .unwrap();
    assert!(world.contains("enabled = false"), "{world}");

    let v = wait_final(&s, &bob, &crash, 600);
    assert_eq!(v["state"], "rejected", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("failed in verification") && reason.contains("ZeroDivisionError"),
        "{reason}"
    );
    let log = bob
        .get(&format!(
            "/api/experiments/{crash}/files/verification/verify.log"
        ))
        .unwrap();
    assert_eq!(log.status, 200);
    assert!(log.text().contains("ZeroDivisionError"), "{}", log.text());

    let v = wait_final(&s, &bob, &fails, 600);
    assert_eq!(v["state"], "failed", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(
        reason.contains("the script failed") && reason.contains("RuntimeError"),
        "{reason}"
    );
    assert_eq!(
        path(&v),
        ["submitted", "verifying", "queued", "running", "failed"]
    );
    // Its log and summary came back all the same.
    let log = bob
        .get(&format!("/api/experiments/{fails}/files/result/log.txt"))
        .unwrap();
    assert!(
        log.text()
            .contains("the robots are not where the script expected"),
        "{}",
        log.text()
    );
    let summary = bob
        .get(&format!(
            "/api/experiments/{fails}/files/result/summary.json"
        ))
        .unwrap();
    assert_eq!(summary.status, 200);
    assert!(
        summary.json()["script"]["message"].is_string(),
        "{}",
        summary.text()
    );

    wait_state(&bob, &endless, "running", 600);
    std::thread::sleep(std::time::Duration::from_secs(2));
    let r = bob
        .post_json(
            &format!("/api/experiments/{endless}/cancel"),
            &Value::Null,
            &[],
        )
        .unwrap();
    assert_eq!(r.status, 202, "{}", r.text());
    let v = wait_final(&s, &bob, &endless, 60);
    assert_eq!(v["state"], "cancelled", "{v}");
    assert_eq!(v["reason"], "cancelled by bob");
    // Its processes are gone.
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!(
        processes_mentioning(&endless).is_empty(),
        "{:?}",
        processes_mentioning(&endless)
    );
    // A final experiment cannot be cancelled again.
    let r = bob
        .post_json(
            &format!("/api/experiments/{endless}/cancel"),
            &Value::Null,
            &[],
        )
        .unwrap();
    assert_eq!(r.status, 409);
}

/// Processes whose command line mentions `text`.
fn processes_mentioning(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(text) {
                out.push(cmd);
            }
        }
    }
    out
}
