//! The `gritsbot-emu` binary as another process would use it: flags, the startup
//! line on stdout, ground truth on a UDP port, exit after --duration-secs.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Command as Process, Stdio};
use std::time::{Duration, Instant};

use firmware::{Command, MacAddress};
use gritsbot_emu::{RefServer, TruthFrame};

#[test]
fn binary_registers_drives_publishes_truth_and_exits() {
    let mut server = RefServer::bind("127.0.0.1:0").unwrap();
    let truth_rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut child = Process::new(env!("CARGO_BIN_EXE_gritsbot-emu"))
        .args([
            "--robots",
            "3",
            "--seed",
            "1",
            "--gap",
            "1,1,1",
            "--slip-std",
            "0",
        ])
        .args(["--server", &server.local_addr().unwrap().to_string()])
        .args([
            "--truth-port",
            &truth_rx.local_addr().unwrap().port().to_string(),
        ])
        .args(["--truth-rate-hz", "50", "--duration-secs", "2.5"])
        .args([
            "--pose",
            "0.5,-0.25,0",
            "--pose",
            "-1,0.5,1.25",
            "--pose",
            "0,0,-3",
        ])
        .stdout(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let ready: serde_json::Value = serde_json::from_str(&line).expect("startup line is JSON");
    let robots = ready["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 3);
    let macs: Vec<MacAddress> = robots
        .iter()
        .map(|r| r["mac"].as_str().unwrap().parse().unwrap())
        .collect();
    assert_eq!(macs[2].to_string(), "02:47:52:00:00:02");
    assert!(
        robots[0]["addr"]
            .as_str()
            .unwrap()
            .starts_with("127.0.0.1:")
    );

    let t0 = Instant::now();
    while server.registered().len() < 3 {
        assert!(t0.elapsed() < Duration::from_secs(3));
        server.poll(Duration::from_millis(10)).unwrap();
    }
    // Robot 0 drives at 0.05 m/s along +x for 0.5 s of commands (+0.5 s watchdog).
    let go = Command::SetVelocities {
        v_mps: 0.05,
        w_radps: 0.0,
    };
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(500) {
        server.send(&macs[0], &go).unwrap();
        server.poll(Duration::from_millis(33)).unwrap();
    }
    let last = Instant::now();
    std::thread::sleep(Duration::from_millis(700));
    // The newest frame: drain what queued up since the start.
    let mut frame = None;
    let mut frames = 0;
    let mut buf = vec![0u8; 65_536];
    truth_rx.set_nonblocking(true).unwrap();
    while let Ok(n) = truth_rx.recv(&mut buf) {
        frame = Some(TruthFrame::parse(&buf[..n]).unwrap());
        frames += 1;
    }
    assert!(frames > 30, "{frames} frames at 50 Hz");
    let f = frame.expect("ground truth arrives");
    let moved = f.get(0).unwrap().x_m - 0.5;
    let want = 0.05 * ((last - start).as_secs_f64() + 0.5);
    assert!(
        (moved - want).abs() < 0.1 * want,
        "moved {moved}, want {want}"
    );
    let r1 = f.get(1).unwrap();
    assert_eq!(
        (r1.x_m, r1.y_m, r1.theta_rad),
        (-1.0, 0.5, 1.25),
        "robot 1 never commanded"
    );
    assert_eq!(f.get(2).unwrap().theta_rad, -3.0);

    let exit_deadline = Instant::now() + Duration::from_secs(5);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < exit_deadline,
            "did not exit after --duration-secs"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success());
}

#[test]
fn bad_flags_fail_with_the_setting_named() {
    let out = Process::new(env!("CARGO_BIN_EXE_gritsbot-emu"))
        .args(["--robots", "2", "--pose", "0,0,0", "--duration-secs", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("poses: 1 given for 2 robots"), "{err}");
    let out = Process::new(env!("CARGO_BIN_EXE_gritsbot-emu"))
        .args(["--gap", "1,2"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("three comma-separated numbers"));
}
