//! The `hwbridge` binary as an operator runs it, against emulated robots: `check`
//! validates, `status` reports the links, `serve` relays another process's
//! command batches (newest step only) to the robots.

mod common;

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use common::{emulator, truth};
use hwbridge::replay::{CommandBatch, encode_batch};

const REGISTRY: &str = "[[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 4\n\
                        [[robots]]\nmac = \"02:47:52:00:00:01\"\nid = 5\n";

fn registry_file(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hwbridge-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("robots.toml");
    std::fs::write(&path, REGISTRY).unwrap();
    path
}

fn hwbridge(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hwbridge"));
    c.args(args);
    c
}

/// Starts the binary and reads the addresses from its first stderr line
/// (`robots on A, poses on P, ...`).
fn spawn(args: &[&str]) -> (Child, Vec<SocketAddr>, BufReader<std::process::ChildStderr>) {
    let mut child = hwbridge(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    let addrs = line
        .trim()
        .split([' ', ','])
        .filter_map(|w| w.parse().ok())
        .collect();
    (child, addrs, err)
}

#[test]
fn check_prints_the_registry_and_names_bad_fields() {
    let path = registry_file("check");
    let out = hwbridge(&["check", "--registry", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("robot   4  02:47:52:00:00:00"), "{text}");
    let bad = path.with_file_name("bad.toml");
    std::fs::write(&bad, "listen = \"nowhere\"\n").unwrap();
    let out = hwbridge(&["check", "--config", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("listen"), "{err}");
}

#[test]
fn status_reports_every_robot_and_its_link() {
    let path = registry_file("status");
    let (child, addrs, _err) = spawn(&[
        "status",
        "--registry",
        path.to_str().unwrap(),
        "--listen",
        "127.0.0.1:0",
        "--pose-listen",
        "127.0.0.1:0",
        "--secs",
        "2",
        "--json",
    ]);
    let _emu = emulator(
        2,
        addrs[0],
        Some(addrs[1]),
        &[[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]],
    );
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let robots = v["report"]["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 2);
    for r in robots {
        assert_eq!(r["condition"], "tracked", "{r}");
        assert_eq!(r["link"]["registrations"], 1, "{r}");
        assert!(r["link"]["heartbeats"].as_u64().unwrap() >= 1, "{r}");
        assert!(r["link"]["rtt_last_s"].as_f64().unwrap() < 0.05, "{r}");
    }
    assert!(
        v["events"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["event"] == "registered")
    );
}

#[test]
fn serve_relays_the_newest_batches_and_stops_the_robots_when_they_stop() {
    let path = registry_file("serve");
    let (child, addrs, _err) = spawn(&[
        "serve",
        "--registry",
        path.to_str().unwrap(),
        "--listen",
        "127.0.0.1:0",
        "--pose-listen",
        "127.0.0.1:0",
        "--commands",
        "127.0.0.1:0",
        "--duration-secs",
        "4",
    ]);
    let emu = emulator(
        2,
        addrs[0],
        Some(addrs[1]),
        &[[-0.5, 0.0, 0.0], [-0.5, 0.3, 0.0]],
    );
    std::thread::sleep(Duration::from_millis(1500));
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let x0 = truth(&emu, 0)[0];
    let y1 = truth(&emu, 1);
    for step in 1..=30u64 {
        let batch = CommandBatch {
            step,
            commands: vec![(4, [0.15, 0.0])],
        };
        tx.send_to(encode_batch(&batch).as_bytes(), addrs[2])
            .unwrap();
        // A reordered copy of an older batch: dropped.
        let old = CommandBatch {
            step: step.saturating_sub(1),
            commands: vec![(4, [0.0, 0.0])],
        };
        tx.send_to(encode_batch(&old).as_bytes(), addrs[2]).unwrap();
        std::thread::sleep(Duration::from_millis(33));
    }
    let x1 = truth(&emu, 0)[0];
    // The sender went quiet: the bridge stops the robot (twin_stall_s, 0.2 s).
    std::thread::sleep(Duration::from_millis(400));
    let x2 = truth(&emu, 0)[0];
    std::thread::sleep(Duration::from_millis(300));
    let x3 = truth(&emu, 0)[0];
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    // 1 s at 0.15 m/s through the gap 0.8645: 0.13 m; older batches would have
    // stopped it every other datagram.
    assert!(x1 - x0 > 0.1, "moved {} m", x1 - x0);
    assert_eq!(x3, x2, "still moving after the sender stopped");
    // Robot 5 was never named: it stood still.
    assert!((truth(&emu, 1)[0] - y1[0]).abs() < 1e-3);
}
