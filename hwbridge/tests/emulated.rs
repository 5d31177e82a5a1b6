//! The bridge against real emulated GRITSBots over UDP on loopback: registration
//! with the limits, 30 Hz commands, heartbeats and link health, the pose feed, and
//! junk on the wire.

mod common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use common::{drive_step, emulator, registry, test_config, truth};
use hwbridge::{Bridge, Condition, EventKind};

const DT_S: f64 = 1.0 / 30.0;

#[test]
fn robots_register_get_the_limits_follow_30_hz_commands_and_report_their_links() {
    let mut bridge = Bridge::start(&test_config(registry(&[10, 11, 12], None))).unwrap();
    let poses = [[-0.5, 0.0, 0.0], [-0.5, 0.3, 0.0], [-0.5, -0.3, 0.0]];
    let emu = emulator(3, bridge.local_addr(), bridge.pose_addr(), &poses);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    let registered = bridge
        .events()
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                EventKind::Registered {
                    registration: 1,
                    ..
                }
            )
        })
        .count();
    assert_eq!(registered, 3);

    // 1.5 s at 0.2 m/s: twice the firmware's default vMax, so only reachable with
    // the limits the bridge sent on registration.
    let start = truth(&emu, 0);
    let mut worst_error_m: f64 = 0.0;
    for step in 0..45u64 {
        let observed = bridge.observe(step as f64 * DT_S);
        // The bridge's view against the truth at the same moment.
        for (i, o) in observed.iter().enumerate() {
            assert_eq!(o.condition, Condition::Tracked, "step {step}: {o:?}");
            let (p, t) = (o.pose.unwrap(), truth(&emu, i));
            worst_error_m = worst_error_m.max((p[0] - t[0]).hypot(p[1] - t[1]));
        }
        bridge.command(step, &[[0.2, 0.0]; 3]);
    }
    let moved_m = truth(&emu, 0)[0] - start[0];
    let report = bridge.report();
    bridge.finish();
    eprintln!("moved {moved_m:.4} m, worst view error {worst_error_m:.4} m");

    // The paper's gap (x' = 0.8645 v) and whole stepper steps: 0.259 m; the
    // default limit would give half. The window allows one step of timing either
    // way and the steppers' quantization (about 1 %).
    assert!((0.22..0.29).contains(&moved_m), "moved {moved_m} m");
    // The feed runs at 30 Hz: a pose is at most one frame (33 ms) old plus
    // delivery and scheduling; at 0.173 m/s, 85 ms of motion is 15 mm.
    assert!(worst_error_m < 0.015, "view vs truth: {worst_error_m} m");
    for r in &report.robots {
        let l = &r.link;
        assert_eq!(l.registrations, 1, "{r:?}");
        assert!(l.heartbeats >= 1, "{r:?}");
        assert_eq!(l.commands_sent, 45, "{r:?}");
        // Loopback: every probe answered quickly.
        assert!(l.probes_answered >= 10, "{r:?}");
        assert!(l.rtt_last_s.unwrap() < 0.05, "{r:?}");
        assert!(l.loss_rate.unwrap() <= 0.1, "{r:?}");
        // 30 commands + 10 probes + 2 limits per second, counted by the robot over
        // its last heartbeat period.
        let rate = l.msg_rec_rate_hz.unwrap();
        assert!((25.0..50.0).contains(&rate), "msgRecRate {rate}");
        assert!(l.battery_volts.unwrap() > 3.5, "{r:?}");
    }
    assert_eq!(report.counters.malformed, 0);
    assert!(report.pose_source.frames > 30, "{:?}", report.pose_source);
}

#[test]
fn junk_and_strangers_are_dropped_and_counted() {
    let mut bridge = Bridge::start(&test_config(registry(&[5], None))).unwrap();
    let to = bridge.local_addr();
    let junk = UdpSocket::bind("127.0.0.1:0").unwrap();
    for bytes in [
        &b"garbage"[..],
        b"{\"msgType\": 97}",
        b"{\"msgType\": 12345}",
        &[0xff; 600],
        b"",
    ] {
        junk.send_to(bytes, to).unwrap();
    }
    // A valid heartbeat from nobody, and a robot that is not in the registry (twice).
    junk.send_to(
        br#"{"msgType":97,"vBat":4,"vBoost":5,"iBat":0.1,"iMotorL":0,"iMotorR":0,"rpsL":0,"rpsR":0,"tempL":25,"tempR":25,"msgRecRate":0,"charging":false}"#,
        to,
    )
    .unwrap();
    junk.send_to(br#"{"MAC": "02:00:00:00:00:99"}"#, to)
        .unwrap();
    junk.send_to(br#"{"MAC": "02:00:00:00:00:99"}"#, to)
        .unwrap();
    // Junk on the pose feed too.
    junk.send_to(b"{\"1\": 2}", bridge.pose_addr().unwrap())
        .unwrap();

    // The bridge still works: its robot registers and is tracked.
    let _emu = emulator(1, to, bridge.pose_addr(), &[[0.0, 0.0, 0.0]]);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    let deadline = Instant::now() + Duration::from_secs(2);
    while bridge.report().counters.unknown_mac < 2 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    drive_step(&mut bridge, 0, DT_S, &[[0.0, 0.0]]);
    let report = bridge.report();
    assert_eq!(report.counters.malformed, 5, "{:?}", report.counters);
    assert_eq!(report.counters.unknown_sender, 1, "{:?}", report.counters);
    assert_eq!(report.counters.unknown_mac, 2, "{:?}", report.counters);
    assert_eq!(report.pose_source.malformed, 1, "{:?}", report.pose_source);
    let strangers = bridge
        .events()
        .iter()
        .filter(
            |e| matches!(&e.kind, EventKind::UnknownRobot { mac } if mac == "02:00:00:00:00:99"),
        )
        .count();
    assert_eq!(strangers, 1, "reported once per MAC");
}

#[test]
fn a_realtime_bridge_raises_its_command_path_or_says_why_not_and_puts_the_caller_back() {
    // Its own thread: the test harness's threads keep their policy.
    std::thread::spawn(|| {
        let mut config = test_config(registry(&[20], None));
        config.realtime_priority = Some(20);
        let mut bridge = Bridge::start(&config).unwrap();
        let raised: Vec<(String, Option<String>)> = bridge
            .events()
            .into_iter()
            .filter_map(|e| match e.kind {
                EventKind::Realtime {
                    thread,
                    priority: 20,
                    refused,
                } => Some((thread, refused)),
                _ => None,
            })
            .collect();
        let threads: Vec<&str> = raised.iter().map(|(t, _)| t.as_str()).collect();
        assert_eq!(threads, ["caller", "io"], "{raised:?}");
        let granted = raised[0].1.is_none();
        assert_eq!(
            hwbridge::priority::current_fifo_priority(),
            granted.then_some(20),
            "{raised:?}"
        );
        // It still works: a robot registers and follows commands.
        let emu = emulator(
            1,
            bridge.local_addr(),
            bridge.pose_addr(),
            &[[0.0, 0.0, 0.0]],
        );
        bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
        for step in 0..10u64 {
            bridge.observe(step as f64 * DT_S);
            bridge.command(step, &[[0.1, 0.0]]);
        }
        assert_eq!(bridge.report().robots[0].link.commands_sent, 10);
        drop(bridge);
        drop(emu);
        assert_eq!(
            hwbridge::priority::current_fifo_priority(),
            None,
            "back to normal"
        );
    })
    .join()
    .unwrap();
}
