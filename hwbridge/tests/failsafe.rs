//! The failsafes against real emulated robots: the twin stalls, a pose goes stale,
//! a robot reboots, a link dies and comes back, the WiFi loses and reorders
//! datagrams. Times of motion are read in the emulator's own clock (the one its
//! firmware watchdog runs on), so a slow machine stretches both sides alike.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::{bridge_behind_relay, drive_step, emulator, registry, test_config, truth};
use firmware::Command;
use hwbridge::pose::{self, PoseKey};
use hwbridge::{Bridge, Condition, EventKind, PoseSettings};

const DT_S: f64 = 1.0 / 30.0;
fn wait_for(what: &str, timeout: Duration, mut ok: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !ok() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn has_event(bridge: &Bridge, robot: Option<u32>, f: impl Fn(&EventKind) -> bool) -> bool {
    bridge
        .events()
        .iter()
        .any(|e| e.robot == robot && f(&e.kind))
}

#[test]
fn a_stalled_twin_gets_every_robot_stopped_before_the_firmware_watchdog() {
    let mut bridge = Bridge::start(&test_config(registry(&[0, 1], None))).unwrap();
    let emu = emulator(
        2,
        bridge.local_addr(),
        bridge.pose_addr(),
        &[[-0.5, 0.0, 0.0], [-0.5, 0.4, 0.0]],
    );
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    for step in 0..15 {
        bridge.observe(step as f64 * DT_S);
        bridge.command(step, &[[0.1, 0.0]; 2]);
    }
    let stop = AtomicBool::new(false);
    let (samples, last_command_emu_s) = std::thread::scope(|s| {
        let sampler = s.spawn(|| common::sample_truth(&emu, &stop));
        let last_command_emu_s = emu.truth().t_secs;
        // The twin stalls: no more commands for 0.6 s.
        std::thread::sleep(Duration::from_millis(600));
        stop.store(true, Ordering::Relaxed);
        (sampler.join().unwrap(), last_command_emu_s)
    });
    // The bridge stops both after `twin_stall_s` (0.2 s), well before the robots'
    // own 500 ms watchdog would.
    for id in 0..2 {
        let after_s = common::last_moved_s(&samples, id, last_command_emu_s, f64::INFINITY)
            - last_command_emu_s;
        eprintln!("stall: robot {id} stopped {after_s:.3} s after the last command");
        // 0.2 s + one 5 ms failsafe tick + one firmware poll (5 ms) + the command
        // read being up to a step old; 0.3 s is well under the watchdog.
        assert!(
            after_s < 0.3,
            "robot {id} stopped {after_s} s after the last command"
        );
    }
    assert!(has_event(&bridge, None, |k| matches!(
        k,
        EventKind::TwinStalled { .. }
    )));
    assert!(bridge.report().stalled);
    // Commands resume: so does motion.
    let before = truth(&emu, 0);
    for step in 15..30 {
        bridge.observe(step as f64 * DT_S);
        bridge.command(step, &[[0.1, 0.0]; 2]);
    }
    assert!(truth(&emu, 0)[0] - before[0] > 0.02);
    assert!(has_event(&bridge, None, |k| matches!(
        k,
        EventKind::TwinResumed { .. }
    )));
    bridge.finish();
}

#[test]
fn a_stale_pose_stops_its_robot_and_the_others_drive_on() {
    let mut config = test_config(registry(&[0, 1], None));
    config.pose = PoseSettings::Channel;
    let (poses, source) = pose::channel();
    let mut bridge = Bridge::start_with_source(&config, Some(Box::new(source))).unwrap();
    let emu = emulator(
        2,
        bridge.local_addr(),
        None,
        &[[-0.5, 0.0, 0.0], [-0.5, 0.4, 0.0]],
    );
    // A tracker that sees robot 1 only until it is told to stop.
    let feed = |emu: &gritsbot_emu::Emulator, with_1: bool| {
        let f = emu.truth();
        for s in &f.robots {
            if s.id == 0 || with_1 {
                poses.send(
                    PoseKey::Mac(s.mac),
                    [s.x_m, s.y_m, s.theta_rad],
                    Some(f.t_secs),
                );
            }
        }
    };
    let mut step = 0u64;
    let mut run = |bridge: &mut Bridge, steps: u64, with_1: bool| {
        for _ in 0..steps {
            feed(&emu, with_1);
            let observed = bridge.observe(step as f64 * DT_S);
            let commands: Vec<[f64; 2]> = observed
                .iter()
                .map(|o| {
                    if o.condition.is_tracked() {
                        [0.1, 0.0]
                    } else {
                        [0.0, 0.0]
                    }
                })
                .collect();
            bridge.command(step, &commands);
            step += 1;
        }
    };
    wait_for("both robots tracked", Duration::from_secs(5), || {
        feed(&emu, true);
        bridge.wait_ready(Some(Duration::from_millis(20))).is_ok()
    });
    run(&mut bridge, 10, true);
    let stop = AtomicBool::new(false);
    let (samples, last_pose_emu_s, x0) = std::thread::scope(|s| {
        let sampler = s.spawn(|| common::sample_truth(&emu, &stop));
        let last_pose_emu_s = emu.truth().t_secs;
        let x0 = truth(&emu, 0)[0];
        run(&mut bridge, 20, false);
        stop.store(true, Ordering::Relaxed);
        (sampler.join().unwrap(), last_pose_emu_s, x0)
    });
    // Robot 0 kept driving; robot 1 is lost as stale and stopped.
    assert!(truth(&emu, 0)[0] - x0 > 0.04);
    assert!(has_event(&bridge, Some(1), |k| *k
        == EventKind::Lost {
            condition: Condition::Stale
        }));
    let after_s =
        common::last_moved_s(&samples, 1, last_pose_emu_s, f64::INFINITY) - last_pose_emu_s;
    eprintln!("stale: robot 1 stopped {after_s:.3} s after its last pose");
    // 0.2 s pose limit + a failsafe tick and a firmware poll (5 ms each) + one step.
    assert!(after_s < 0.3, "stopped {after_s} s after its last pose");
    assert!(bridge.report().robots[1].link.stops_sent > 0);
    // The tracker sees it again: it is followed again.
    run(&mut bridge, 10, true);
    assert!(has_event(&bridge, Some(1), |k| matches!(
        k,
        EventKind::Recovered { .. }
    )));
    bridge.finish();
}

#[test]
fn a_rebooted_robot_registers_again_gets_its_limits_and_rejoins() {
    let mut bridge = Bridge::start(&test_config(registry(&[7], None))).unwrap();
    let emu = emulator(
        1,
        bridge.local_addr(),
        bridge.pose_addr(),
        &[[-0.6, 0.0, 0.0]],
    );
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    // Deep sleep ends in a reboot: unregistered, default limits.
    assert!(bridge.send(7, &Command::DeepSleep { duration_secs: 0.8 }));
    wait_for("the reboot", Duration::from_secs(5), || {
        has_event(&bridge, Some(7), |k| {
            matches!(
                k,
                EventKind::Registered {
                    registration: 2,
                    ..
                }
            )
        })
    });
    assert!(has_event(&bridge, Some(7), |k| *k
        == EventKind::Lost {
            condition: Condition::LinkDown
        }));
    assert!(has_event(
        &bridge,
        Some(7),
        |k| matches!(&k, EventKind::Status { msg, .. } if msg == "sleeping")
    ));
    bridge.wait_ready(Some(Duration::from_secs(2))).unwrap();
    // It drives at the bridge's 0.2 m/s again, not the firmware's default 0.1 m/s.
    let x0 = truth(&emu, 0)[0];
    for step in 0..30 {
        drive_step(&mut bridge, step, DT_S, &[[2.0, 0.0]]);
    }
    let speed_mps = (truth(&emu, 0)[0] - x0) / 1.0;
    bridge.finish();
    // 0.15 m/s from the go-to law times the gap 0.8645: 0.13 m/s, against at most
    // 0.086 m/s under the default limit; a step of timing either way.
    assert!(speed_mps > 0.11, "{speed_mps} m/s");
    assert!(has_event(&bridge, Some(7), |k| matches!(
        k,
        EventKind::Recovered { .. }
    )));
}

#[test]
fn a_dead_link_stops_its_robot_within_500_ms_and_it_rejoins_when_the_link_returns() {
    let (proxy, mut bridge) = bridge_behind_relay(&[0, 1, 2], 3);
    let poses = [[-0.6, -0.4, 0.0], [-0.6, 0.0, 0.0], [-0.6, 0.4, 0.0]];
    let emu = emulator(3, proxy.front(), bridge.pose_addr(), &poses);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    let victim = emu.robots()[1].addr;
    let stop = AtomicBool::new(false);
    let (samples, kill_emu_s, lost_after_s, x_at_kill) = std::thread::scope(|s| {
        let sampler = s.spawn(|| common::sample_truth(&emu, &stop));
        let mut step = 0u64;
        let mut drive = |bridge: &mut Bridge| {
            let observed = bridge.observe(step as f64 * DT_S);
            let commands: Vec<[f64; 2]> = observed
                .iter()
                .map(|o| {
                    if o.condition.is_tracked() {
                        [0.1, 0.0]
                    } else {
                        [0.0, 0.0]
                    }
                })
                .collect();
            bridge.command(step, &commands);
            step += 1;
            observed
        };
        for _ in 0..15 {
            drive(&mut bridge);
        }
        proxy.set(|f| f.dead.push(victim));
        let (kill_emu_s, killed_at) = (emu.truth().t_secs, Instant::now());
        let x_at_kill: Vec<f64> = (0..3).map(|i| truth(&emu, i)[0]).collect();
        let mut lost_after_s = None;
        for _ in 0..30 {
            let observed = drive(&mut bridge);
            if lost_after_s.is_none() && observed[1].condition == Condition::LinkDown {
                lost_after_s = Some(killed_at.elapsed().as_secs_f64());
            }
            assert!(observed[0].condition.is_tracked() && observed[2].condition.is_tracked());
        }
        stop.store(true, Ordering::Relaxed);
        (sampler.join().unwrap(), kill_emu_s, lost_after_s, x_at_kill)
    });
    // The robot's own watchdog stops it 500 ms after the last datagram it got,
    // which left the relay before the kill; the samples are 1 ms apart and the
    // firmware polls every 5 ms: 10 ms of slack.
    let moved_at = common::last_moved_s(&samples, 1, kill_emu_s, f64::INFINITY);
    let stop_s = moved_at - kill_emu_s;
    eprintln!(
        "dead link: stopped {stop_s:.3} s after the kill, marked lost after {lost_after_s:?} s"
    );
    assert!(stop_s <= 0.51, "stopped {stop_s} s after the link died");
    // The bridge marks it lost after `link_timeout_s` (0.35 s) of silence; probes
    // go out every 100 ms, and the twin sees it at its next step (33 ms).
    let lost_after_s = lost_after_s.expect("never marked lost");
    assert!(lost_after_s < 0.5, "marked lost after {lost_after_s} s");
    assert!(has_event(&bridge, Some(1), |k| *k
        == EventKind::Lost {
            condition: Condition::LinkDown
        }));
    // The others drove on all along.
    for i in [0, 2] {
        assert!(
            truth(&emu, i)[0] - x_at_kill[i] > 0.05,
            "robot {i} stopped too"
        );
    }
    // The link comes back: the robot is heard again, followed and driven.
    proxy.set(|f| f.dead.clear());
    let x1 = truth(&emu, 1)[0];
    for step in 45..90 {
        drive_step(
            &mut bridge,
            step,
            DT_S,
            &[[1.5, -0.4], [1.5, 0.0], [1.5, 0.4]],
        );
    }
    assert!(has_event(&bridge, Some(1), |k| matches!(
        k,
        EventKind::Recovered { .. }
    )));
    assert!(truth(&emu, 1)[0] - x1 > 0.05, "robot 1 did not rejoin");
    bridge.finish();
}

#[test]
fn lost_and_reordered_datagrams_are_tolerated_and_measured() {
    let (proxy, mut bridge) = bridge_behind_relay(&[0, 1, 2], 5);
    let poses = [[-0.4, -0.3, 0.0], [-0.4, 0.0, 0.0], [-0.4, 0.3, 0.0]];
    let goals = [[0.0, -0.1], [0.0, 0.0], [0.0, 0.1]];
    let emu = emulator(3, proxy.front(), bridge.pose_addr(), &poses);
    bridge.wait_ready(Some(Duration::from_secs(5))).unwrap();
    // A fifth of the datagrams to the robots are lost, the rest delayed by up to
    // 40 ms, so they overtake each other.
    proxy.set(|f| {
        f.loss_to_robot = 0.2;
        f.reorder_s = 0.04;
    });
    for step in 0..(6.0 / DT_S) as u64 {
        drive_step(&mut bridge, step, DT_S, &goals);
    }
    // Only the newest step counts on the bridge's side too.
    let sent = bridge.report().robots[0].link.commands_sent;
    bridge.command(3, &[[0.2, 0.0]; 3]);
    let report = bridge.report();
    assert_eq!(report.counters.stale_commands, 1);
    assert_eq!(report.robots[0].link.commands_sent, sent);
    bridge.finish();
    for (i, g) in goals.iter().enumerate() {
        let p = truth(&emu, i);
        // A lost command is replaced by the next one 33 ms later; a late one holds
        // an older speed for at most 40 ms: the goals are still reached (go-to
        // tolerance 1 cm, plus the last stepper step and feed delay).
        assert!(
            (p[0] - g[0]).hypot(p[1] - g[1]) < 0.03,
            "robot {i} at {p:?}"
        );
    }
    for r in &report.robots {
        // Probe loss over the last 50 probes: 20 % expected, binomial std 5.7 %.
        let loss = r.link.loss_rate.unwrap();
        eprintln!(
            "lossy link: robot {} probe loss {loss:.3}, final pose {:?}",
            r.id, r.pose
        );
        assert!((0.05..0.4).contains(&loss), "robot {}: loss {loss}", r.id);
        assert_eq!(r.condition, Condition::Tracked);
    }
}
