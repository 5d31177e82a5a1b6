//! End to end over real UDP on loopback: 20 emulated robots register with the
//! reference server, follow velocity commands at 30 Hz, report heartbeats, and stop
//! when the server goes silent. About 4 seconds of wall time.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use firmware::Command;
use gritsbot_emu::{Emulator, EmulatorConfig, RefServer, TruthFrame};

const ROBOTS: usize = 20;
const COMMAND_HZ: f64 = 30.0;
const COMMAND_SECS: f64 = 2.0;

/// Polls `server` until `n` robots have registered (at most 10 s).
fn wait_registered(server: &mut RefServer, n: usize) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while server.registered().len() < n {
        assert!(Instant::now() < deadline, "{:?}", server.registered());
        server.poll(Duration::from_millis(10)).unwrap();
    }
}

fn command_for(i: usize) -> (f32, f32) {
    let v_mps = 0.03 + 0.002 * i as f32;
    let w_radps = if i.is_multiple_of(2) { 0.0 } else { 0.6 };
    (v_mps, w_radps)
}

/// Where the paper's gap model puts a robot after driving (v, w) for `t` seconds.
fn expected(p0: (f64, f64, f64), v: f64, w: f64, t: f64) -> (f64, f64, f64) {
    let [a1, a2, a3] = gritsbot_emu::config::PAPER_GAP;
    let (x0, y0, th0) = p0;
    if w == 0.0 {
        return (
            x0 + a1 * v * th0.cos() * t,
            y0 + a2 * v * th0.sin() * t,
            th0,
        );
    }
    let th = th0 + a3 * w * t;
    let k = v / (a3 * w);
    (
        x0 + a1 * k * (th.sin() - th0.sin()),
        y0 - a2 * k * (th.cos() - th0.cos()),
        th,
    )
}

#[test]
fn twenty_robots_register_follow_30_hz_commands_and_stop_when_the_server_goes_silent() {
    let mut server = RefServer::bind("127.0.0.1:0").unwrap();
    let truth_rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    truth_rx.set_nonblocking(true).unwrap();
    let emu = Emulator::spawn(EmulatorConfig {
        robots: ROBOTS,
        server: server.local_addr().unwrap(),
        truth_to: Some(truth_rx.local_addr().unwrap()),
        seed: 42,
        ..EmulatorConfig::default()
    })
    .unwrap();
    let macs: Vec<_> = emu.robots().iter().map(|r| r.mac).collect();
    server.allow_only(macs.clone());
    let start = Instant::now();
    let p0 = emu.truth();

    // Registration: every robot broadcasts right after boot.
    while server.registered().len() < ROBOTS {
        assert!(
            start.elapsed() < Duration::from_secs(3),
            "registered only {:?}",
            server.registered()
        );
        server.poll(Duration::from_millis(10)).unwrap();
    }
    let registered_after = start.elapsed();

    // Commands at 30 Hz for 2 s.
    let mut truth_frames: Vec<TruthFrame> = Vec::new();
    let mut buf = vec![0u8; 65_536];
    let mut drain_truth = |frames: &mut Vec<TruthFrame>| {
        while let Ok(n) = truth_rx.recv(&mut buf) {
            frames.push(TruthFrame::parse(&buf[..n]).expect("ground truth parses"));
        }
    };
    let first_send = Instant::now();
    let mut last_send = first_send;
    let mut sends = 0u32;
    while first_send.elapsed().as_secs_f64() < COMMAND_SECS {
        for (i, mac) in macs.iter().enumerate() {
            let (v_mps, w_radps) = command_for(i);
            server
                .send(mac, &Command::SetVelocities { v_mps, w_radps })
                .unwrap();
        }
        last_send = Instant::now();
        sends += 1;
        let next = first_send + Duration::from_secs_f64(sends as f64 / COMMAND_HZ);
        server
            .poll(next.saturating_duration_since(Instant::now()))
            .unwrap();
        drain_truth(&mut truth_frames);
    }
    let silent_at = Instant::now();

    // Silence: the robots must stop 500 ms after the last command.
    server.poll(Duration::from_millis(800)).unwrap();
    let p1 = emu.truth();
    server.poll(Duration::from_millis(500)).unwrap();
    let p2 = emu.truth();
    drain_truth(&mut truth_frames);

    let moving_secs = (last_send - first_send).as_secs_f64() + 0.5;
    let mut worst_rel_err: f64 = 0.0;
    for (i, mac) in macs.iter().enumerate() {
        let (a, b, c) = (p0.get(i).unwrap(), p1.get(i).unwrap(), p2.get(i).unwrap());
        assert_eq!(
            (b.x_m, b.y_m, b.theta_rad),
            (c.x_m, c.y_m, c.theta_rad),
            "robot {i} still moving after silence"
        );
        let (v, w) = command_for(i);
        let want = expected((a.x_m, a.y_m, a.theta_rad), v as f64, w as f64, moving_secs);
        let dist_want = ((want.0 - a.x_m).powi(2) + (want.1 - a.y_m).powi(2)).sqrt();
        let err = ((b.x_m - want.0).powi(2) + (b.y_m - want.1).powi(2)).sqrt();
        worst_rel_err = worst_rel_err.max(err / dist_want);
        // 7 %: start and stop are timed by two threads on a shared machine (a few
        // tens of ms over 2.5 s); a missing gap (13.5 %) or watchdog delay (20 %) fails.
        assert!(
            err < 0.07 * dist_want,
            "robot {i}: at ({:.4}, {:.4}), model says ({:.4}, {:.4})",
            b.x_m,
            b.y_m,
            want.0,
            want.1
        );
        // Heading: 5 % plus 0.02 rad for slip and for the wheels' partial steps (one
        // step of difference between the wheels is 0.015 rad before the gap).
        let theta_tol = 0.05 * (want.2 - a.theta_rad).abs() + 0.02;
        assert!(
            (b.theta_rad - want.2).abs() < theta_tol,
            "robot {i}: theta {} want {}",
            b.theta_rad,
            want.2
        );

        // Heartbeats: one per second, all fields; while commanded, ~30 messages/s and
        // turning wheels; after the silence, stopped wheels.
        let rec = server.robot(mac).unwrap();
        assert!(
            rec.heartbeat_count >= 3,
            "robot {i}: {} heartbeats",
            rec.heartbeat_count
        );
        let during: Vec<_> = rec
            .heartbeats
            .iter()
            .filter(|(t, _)| {
                *t > first_send + Duration::from_millis(900)
                    && *t < last_send + Duration::from_millis(400)
            })
            .collect();
        assert!(
            !during.is_empty(),
            "robot {i}: no heartbeat while commanded"
        );
        for (_, h) in &during {
            assert!(
                (20.0..=40.0).contains(&h.msg_rec_rate_hz),
                "robot {i}: msgRecRate {}",
                h.msg_rec_rate_hz
            );
            assert!(h.rps_l > 0.0 && h.rps_r > 0.0, "robot {i}: {h:?}");
            assert!(
                h.v_bat_volts > 3.9 && h.v_boost_volts > 4.5 && !h.charging,
                "robot {i}: {h:?}"
            );
        }
        let (t_last, last) = rec.heartbeats.back().unwrap();
        assert!(
            *t_last > silent_at + Duration::from_millis(600),
            "robot {i}: no heartbeat after the silence"
        );
        assert_eq!((last.rps_l, last.rps_r), (0.0, 0.0), "robot {i}: {last:?}");
        assert!(rec.radio.is_some(), "robot {i}: no radio report");
        assert!(rec.errors.is_empty(), "robot {i}: {:?}", rec.errors);
    }
    for (i, c) in emu.counters().iter().enumerate() {
        assert_eq!(c.rejected(), 0, "robot {i}: {c:?}");
        assert_eq!(c.watchdog_stops, 1, "robot {i}: {c:?}");
        assert!(
            c.accepted as f64 >= 0.9 * sends as f64,
            "robot {i}: {c:?}, {sends} sent"
        );
    }
    assert_eq!(server.rejected, 0);

    // The ground-truth stream: ~30 frames/s, every robot in every frame.
    let stream_secs = (Instant::now() - first_send).as_secs_f64();
    assert!(
        truth_frames.len() as f64 > 0.8 * 30.0 * stream_secs,
        "{} frames in {stream_secs:.2} s",
        truth_frames.len()
    );
    for f in &truth_frames {
        assert_eq!(f.robots.len(), ROBOTS);
        for (s, mac) in f.robots.iter().zip(&macs) {
            assert_eq!(s.mac, *mac);
        }
    }
    eprintln!(
        "registered after {registered_after:?}; {sends} command rounds; worst position error {:.2} % of path; {} truth frames; {} long steps",
        100.0 * worst_rel_err,
        truth_frames.len(),
        emu.long_steps()
    );
}

#[test]
fn a_robot_answers_when_a_datagram_arrives_not_at_its_next_tick() {
    let mut server = RefServer::bind("127.0.0.1:0").unwrap();
    // 100 ms between ticks.
    let emu = Emulator::spawn(EmulatorConfig {
        robots: 1,
        server: server.local_addr().unwrap(),
        tick_hz: 10.0,
        ..EmulatorConfig::default()
    })
    .unwrap();
    let mac = emu.robots()[0].mac;
    wait_registered(&mut server, 1);
    let mut fastest = Duration::MAX;
    for _ in 0..3 {
        // Right after a tick: a robot that only read its radio at ticks would
        // answer about 100 ms later.
        let t = emu.truth().t_secs;
        while emu.truth().t_secs == t {
            std::thread::sleep(Duration::from_micros(200));
        }
        let replies = server.robot(&mac).unwrap().replies.len();
        server.send(&mac, &Command::GetBattVolt).unwrap();
        let sent = Instant::now();
        while server.robot(&mac).unwrap().replies.len() == replies {
            assert!(sent.elapsed() < Duration::from_secs(2), "no reply");
            server.poll(Duration::from_millis(1)).unwrap();
        }
        fastest = fastest.min(sent.elapsed());
    }
    // A generous bound: the point is "well before the next tick", not a latency.
    assert!(fastest < Duration::from_millis(50), "{fastest:?}");
}

#[test]
fn robots_on_several_threads_register_answer_and_freeze_as_on_one() {
    let mut server = RefServer::bind("127.0.0.1:0").unwrap();
    let emu = Emulator::spawn(EmulatorConfig {
        robots: 7,
        server: server.local_addr().unwrap(),
        threads: 3,
        ..EmulatorConfig::default()
    })
    .unwrap();
    assert_eq!(emu.threads(), 3);
    wait_registered(&mut server, 7);
    // The last thread's last robot freezes; every other robot answers a probe.
    let frozen = emu.robots()[6].mac;
    assert!(emu.set_frozen(6, true));
    assert!(!emu.set_frozen(7, true));
    let t = emu.truth().t_secs;
    while emu.truth().t_secs <= t + 0.05 {
        std::thread::sleep(Duration::from_millis(1));
    }
    let before: Vec<usize> = emu
        .robots()
        .iter()
        .map(|r| server.robot(&r.mac).unwrap().replies.len())
        .collect();
    server.send_all(&Command::GetBattVolt).unwrap();
    server.poll(Duration::from_millis(300)).unwrap();
    for (r, n) in emu.robots().iter().zip(before) {
        let replies = server.robot(&r.mac).unwrap().replies.len() - n;
        assert_eq!(replies, usize::from(r.mac != frozen), "robot {}", r.id);
    }
    // One view of all of them, by id.
    let truth = emu.truth();
    let ids: Vec<usize> = truth.robots.iter().map(|s| s.id).collect();
    assert_eq!(ids, (0..7).collect::<Vec<_>>());
    assert_eq!(emu.counters().len(), 7);
}

#[test]
fn the_moment_a_command_changes_a_robots_drive_is_reported_on_the_hosts_clock() {
    let mut server = RefServer::bind("127.0.0.1:0").unwrap();
    let emu = Emulator::spawn(EmulatorConfig {
        robots: 4,
        server: server.local_addr().unwrap(),
        threads: 2,
        ..EmulatorConfig::default()
    })
    .unwrap();
    wait_registered(&mut server, 4);
    let before = emu.drive_change_times();
    assert_eq!(before.len(), 4);
    // Robot 2 (on the second thread) gets a new velocity; the others nothing.
    let mac = emu.robots()[2].mac;
    let sent = Instant::now();
    server
        .send(
            &mac,
            &Command::SetVelocities {
                v_mps: 0.05,
                w_radps: 0.5,
            },
        )
        .unwrap();
    server.poll(Duration::from_millis(100)).unwrap();
    let after = emu.drive_change_times();
    for (id, (b, a)) in before.iter().zip(&after).enumerate() {
        if id == 2 {
            let at = a.expect("robot 2's drive changed");
            assert!(
                // The emulator's clock counts whole microseconds.
                at + Duration::from_micros(1) >= sent && at <= sent + Duration::from_millis(50),
                "changed {:?} after the send",
                at.checked_duration_since(sent)
            );
        } else {
            assert_eq!(a, b, "robot {id} got no command");
        }
    }
}
