//! The fleet in simulated time, with the reference server in lockstep over loopback:
//! determinism, battery life and charging end to end, and garbage over real UDP.

use std::time::Duration as StdDuration;

use firmware::Command;
use firmware::time::Duration;
use gritsbot_emu::{ChargerPad, EmulatorConfig, Fleet, PlantConfig, Pose2, RefServer};

const TICK: Duration = Duration::from_millis(5);

fn fleet(config: EmulatorConfig) -> (Fleet, RefServer) {
    let server = RefServer::bind("127.0.0.1:0").unwrap();
    let fleet = Fleet::new(EmulatorConfig {
        server: server.local_addr().unwrap(),
        ..config
    })
    .unwrap();
    (fleet, server)
}

/// Steps until every robot is registered.
fn register(fleet: &mut Fleet, server: &mut RefServer) {
    for _ in 0..1000 {
        fleet.step(TICK);
        server.poll_pending().unwrap();
        if server.registered().len() == fleet.robots().len() {
            // Let the answers arrive.
            for _ in 0..10 {
                fleet.step(Duration::ZERO);
            }
            return;
        }
    }
    panic!("not all registered");
}

/// Sends `command` to robot `id` and polls (without moving time) until it was read,
/// so that runs are repeatable even if loopback delivery is not instant.
fn send(fleet: &mut Fleet, server: &RefServer, id: usize, command: &Command) {
    let mac = fleet.robots()[id].mac;
    let before = fleet.counters()[id].datagrams;
    server.send(&mac, command).unwrap();
    for _ in 0..10_000 {
        fleet.step(Duration::ZERO);
        if fleet.counters()[id].datagrams > before {
            return;
        }
        std::thread::sleep(StdDuration::from_micros(50));
    }
    panic!("robot {id} never received {command:?}");
}

fn scripted_run(seed: u64) -> String {
    let (mut f, mut server) = fleet(EmulatorConfig {
        robots: 3,
        seed,
        ..EmulatorConfig::default()
    });
    register(&mut f, &mut server);
    for k in 0..30 {
        for id in 0..3 {
            let w_radps = [0.0, 1.0, -2.0][id];
            send(
                &mut f,
                &server,
                id,
                &Command::SetVelocities {
                    v_mps: 0.06,
                    w_radps,
                },
            );
        }
        for _ in 0..20 {
            f.step(TICK);
        }
        if k % 10 == 0 {
            server.poll_pending().unwrap();
        }
    }
    f.truth()
        .robots
        .iter()
        .map(|s| format!("{:?} ", (s.x_m, s.y_m, s.theta_rad)))
        .collect()
}

#[test]
fn same_seed_same_trajectories() {
    let a = scripted_run(9);
    assert_eq!(a, scripted_run(9), "bit-identical with the same seed");
    assert_ne!(a, scripted_run(10), "the seed reaches the noise");
}

#[test]
fn forty_minutes_of_driving_then_a_brown_out() {
    let (mut f, mut server) = fleet(EmulatorConfig {
        robots: 1,
        ..EmulatorConfig::default()
    });
    register(&mut f, &mut server);
    let mac = f.robots()[0].mac;
    let step = Duration::from_millis(50);
    let mut died_at_min = None;
    let mut warned_at_min = None;
    // Full speed under the default limits (0.1 m/s, 3.18 rps per wheel), a command
    // every 400 ms of simulated time, for up to an hour.
    for k in 0..(60 * 60 * 20) {
        if k % 8 == 0 && died_at_min.is_none() {
            server
                .send(
                    &mac,
                    &Command::SetVelocities {
                        v_mps: 0.1,
                        w_radps: 0.0,
                    },
                )
                .unwrap();
        }
        f.step(step);
        server.poll_pending().unwrap();
        let minutes = f.now().as_secs_f64() / 60.0;
        let rec = server.robot(&mac).unwrap();
        if warned_at_min.is_none() && rec.statuses.iter().any(|s| s.msg == "battery warning") {
            warned_at_min = Some(minutes);
        }
        if f.truth().robots[0].power_data_volts <= 3.0 {
            died_at_min = Some(minutes);
            break;
        }
    }
    let died = died_at_min.expect("battery never ran out");
    let warned = warned_at_min.expect("no battery warning");
    eprintln!("battery warning at {warned:.1} min, brown-out at {died:.1} min");
    // 0.12 A + 2 x (0.2 + 0.01 x 3.18) A = 0.584 A: 400 mAh last 41.1 min.
    assert!((39.0..=43.0).contains(&died), "died after {died} min");
    assert!(
        warned < died - 0.5 && warned > died - 6.0,
        "warning at {warned}, died at {died}"
    );
    // Without power the robot is still and silent.
    let beats = server.robot(&mac).unwrap().heartbeat_count;
    let pose = f.truth().robots[0];
    for _ in 0..200 {
        f.step(step);
    }
    server.poll_pending().unwrap();
    assert_eq!(server.robot(&mac).unwrap().heartbeat_count, beats);
    assert_eq!(f.truth().robots[0].x_m, pose.x_m);
}

#[test]
fn charges_on_a_pad_in_about_45_minutes() {
    let (mut f, mut server) = fleet(EmulatorConfig {
        robots: 1,
        initial_soc: 0.0,
        chargers: vec![ChargerPad {
            x_m: -1.35,
            y_m: -0.75,
            radius_m: 0.05,
            faulty: false,
        }],
        ..EmulatorConfig::default()
    });
    let mac = f.robots()[0].mac;
    let step = Duration::from_millis(50);
    let mut events = Vec::new();
    for _ in 0..(60 * 60 * 20) {
        f.step(step);
        server.poll_pending().unwrap();
        if let Some(rec) = server.robot(&mac) {
            while events.len() < rec.statuses.len() {
                events.push((
                    rec.statuses[events.len()].msg.to_string(),
                    f.now().as_secs_f64() / 60.0,
                ));
            }
        }
        if events.iter().any(|(m, _)| m == "charged") {
            break;
        }
    }
    eprintln!("{events:?}");
    let texts: Vec<&str> = events.iter().map(|(m, _)| m.as_str()).collect();
    // Registration reports what the robot was already doing, and that the empty cell
    // is below 3.5 V even while charging.
    assert_eq!(texts, ["charging", "battery warning", "charged"]);
    let charged_at = events[2].1;
    assert!(
        (42.0..=48.0).contains(&charged_at),
        "charged after {charged_at} min"
    );
    let s = f.truth().robots[0];
    assert!(!s.charging && s.power_data_volts > 4.1, "{s:?}");
}

#[test]
fn garbage_over_udp_is_counted_and_the_robot_keeps_working() {
    let (mut f, mut server) = fleet(EmulatorConfig {
        robots: 1,
        plant: PlantConfig {
            slip_std: 0.0,
            ..PlantConfig::default()
        },
        ..EmulatorConfig::default()
    });
    register(&mut f, &mut server);
    let mac = f.robots()[0].mac;
    let mut big = vec![b'{'; 9000];
    big.push(b'}');
    let garbage: [&[u8]; 6] = [
        b"",
        b"\xff\xfe",
        b"{\"msgType\":3,\"v\":",
        b"[[[[[[[[",
        &big,
        b"{\"msgType\":3,\"v\":\"x\",\"w\":0}",
    ];
    let mut sent = 0;
    for round in 0..50 {
        for g in garbage {
            server.send_raw(&mac, g).unwrap();
            sent += 1;
        }
        if round % 10 == 0 {
            for _ in 0..5 {
                f.step(TICK);
            }
        }
    }
    for _ in 0..200 {
        f.step(Duration::ZERO);
        if f.counters()[0].rejected() == sent {
            break;
        }
        std::thread::sleep(StdDuration::from_micros(100));
    }
    let c = f.counters()[0];
    assert_eq!(c.rejected(), sent, "{c:?}");
    assert_eq!(
        (c.oversized, c.truncated, c.bad_field),
        (50, 100, 50),
        "{c:?}"
    );
    // Still follows a good command.
    let x0 = f.truth().robots[0].x_m;
    send(
        &mut f,
        &server,
        0,
        &Command::SetVelocities {
            v_mps: 0.05,
            w_radps: 0.0,
        },
    );
    for _ in 0..40 {
        f.step(TICK);
    }
    assert!(f.truth().robots[0].x_m > x0 + 0.005);
}

#[test]
fn a_robot_served_between_steps_drives_on_its_old_speed_until_then() {
    // No gap, no slip, continuous wheels: the body moves exactly as commanded.
    let (mut f, mut server) = fleet(EmulatorConfig {
        robots: 1,
        plant: PlantConfig {
            gap: [1.0; 3],
            slip_std: 0.0,
            whole_steps: false,
        },
        ..EmulatorConfig::default()
    });
    register(&mut f, &mut server);
    let drive = Command::SetVelocities {
        v_mps: 0.05,
        w_radps: 0.0,
    };
    send(&mut f, &server, 0, &drive);
    for _ in 0..4 {
        f.step(TICK);
    }
    let x = |f: &Fleet| f.truth().robots[0].x_m;
    let x0 = x(&f);
    f.step(TICK);
    let per_tick_m = x(&f) - x0;
    assert!(per_tick_m > 0.0);
    // A stop arrives 2 ms into the next tick and is served at once: the body drove
    // 2 ms at the old speed, then stands for the rest of the tick.
    let x1 = x(&f);
    let mac = f.robots()[0].mac;
    let served_at = f.now() + Duration::from_millis(2);
    let before = f.counters()[0].datagrams;
    server.send(&mac, &Command::StopAllRobots).unwrap();
    for _ in 0..10_000 {
        // Serving again at the same moment moves no time on.
        f.serve(0, served_at);
        if f.counters()[0].datagrams > before {
            break;
        }
        std::thread::sleep(StdDuration::from_micros(50));
    }
    assert_eq!(f.counters()[0].datagrams, before + 1, "the stop was read");
    assert_eq!(
        f.firmware(0).unwrap().drive(),
        firmware::robot::Drive::Stopped
    );
    f.step(TICK);
    let moved_m = x(&f) - x1;
    assert!(
        (moved_m - per_tick_m * 2.0 / 5.0).abs() < 1e-9,
        "{moved_m} m, a tick is {per_tick_m} m"
    );
    // Serving an unknown robot does nothing.
    assert!(!f.serve(7, served_at));
}

#[test]
fn a_robot_on_a_broken_pad_reports_charging_failed() {
    let pad = |x_m, faulty| ChargerPad {
        x_m,
        y_m: -0.75,
        radius_m: 0.05,
        faulty,
    };
    let on = |x_m| Pose2 {
        x_m,
        y_m: -0.75,
        theta_rad: 0.0,
    };
    let (mut f, mut server) = fleet(EmulatorConfig {
        robots: 2,
        initial_soc: 0.5,
        poses: vec![on(-1.0), on(-0.5)],
        chargers: vec![pad(-1.0, true), pad(-0.5, false)],
        ..EmulatorConfig::default()
    });
    register(&mut f, &mut server);
    for _ in 0..200 {
        f.step(TICK);
        server.poll_pending().unwrap();
    }
    let statuses = |i: usize| -> Vec<String> {
        let mac = f.robots()[i].mac;
        let rec = server.robot(&mac).unwrap();
        rec.statuses.iter().map(|s| s.msg.to_string()).collect()
    };
    assert_eq!(statuses(0), ["charging failed"], "the broken pad's robot");
    assert_eq!(statuses(1), ["charging"], "the good pad's robot");
    let truth = f.truth().robots;
    assert!(!truth[0].charging && truth[1].charging, "{truth:?}");
}
