//! The state's reactions under a test's clock: registration answers, conditions
//! and their events, the stall failsafe. A real loopback socket stands for the
//! robot, so what the bridge sends is read back with the firmware's own codec.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use firmware::hal::Network;
use firmware::protocol::HostConfig;
use firmware::{Command, MacAddress};

use super::*;
use crate::config::{DriveLimits, FailsafeLimits};
use crate::events::{Condition, EventKind};
use crate::pose::{PoseKey, PoseObservation};
use crate::registry::{Registry, RegistryEntry};

const MAC: &str = "02:47:52:00:00:05";

fn setup() -> (State, UdpSocket, UdpSocket) {
    let mac: MacAddress = MAC.parse().unwrap();
    let registry = Registry::new(vec![RegistryEntry {
        mac,
        id: 9,
        send_to_port: Some(6001),
        receive_on_port: 6002,
    }])
    .unwrap();
    let host = HostConfig {
        host: "127.0.0.1".parse().unwrap(),
        send_to_port: 4999,
        network: Network {
            ssid: heapless::String::try_from("lab").unwrap(),
            passphrase: heapless::String::new(),
            channel: Some(3),
            receive_on_port: 4998,
        },
    };
    let mut state = State::new(
        &registry,
        FailsafeLimits::default(),
        DriveLimits::default(),
        host,
    );
    state.robots[0].attached = true;
    let bridge = UdpSocket::bind("127.0.0.1:0").unwrap();
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot
        .set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    (state, bridge, robot)
}

fn received(robot: &UdpSocket) -> Vec<Command> {
    let mut out = Vec::new();
    let mut buf = [0u8; 600];
    robot.set_nonblocking(true).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    while let Ok(n) = robot.recv(&mut buf) {
        out.push(Command::parse(&buf[..n]).unwrap());
    }
    out
}

fn register(state: &mut State, bridge: &UdpSocket, robot: &UdpSocket, now: Instant) {
    let wire = Wire { socket: bridge };
    let from = robot.local_addr().unwrap();
    state.handle_datagram(
        &wire,
        format!("{{\"MAC\": \"{MAC}\"}}").as_bytes(),
        from,
        now,
    );
}

fn pose(state: &mut State, at: Instant, t_s: f64) {
    state.offer_poses(&[PoseObservation {
        key: PoseKey::Id(9),
        pose: [0.1, 0.2, 0.3],
        source_time_s: Some(t_s),
        received_at: at,
    }]);
}

#[test]
fn registration_names_the_registry_ports_and_sends_the_limits() {
    let (mut state, bridge, robot) = setup();
    register(&mut state, &bridge, &robot, Instant::now());
    let got = received(&robot);
    let Command::HostIp(h) = &got[0] else {
        panic!("{got:?}")
    };
    assert_eq!(h.send_to_port, 6001);
    assert_eq!(h.network.receive_on_port, 6002);
    assert_eq!(h.network.ssid.as_str(), "lab");
    assert_eq!(
        got[1],
        Command::SetVelocitiesMax {
            v_max_mps: 0.2,
            w_max_degps: 720.0
        }
    );
    assert_eq!(got[2], Command::SetRpsMax { rps_max: 8.0 });
    assert_eq!(state.robots[0].link.registrations, 1);
}

#[test]
fn conditions_follow_the_link_and_the_pose_and_losses_are_logged() {
    let (mut state, bridge, robot) = setup();
    let wire = Wire { socket: &bridge };
    let t0 = Instant::now();
    let at = |ms| t0 + Duration::from_millis(ms);
    assert_eq!(state.condition_of(0, t0), Condition::Unregistered);
    register(&mut state, &bridge, &robot, t0);
    assert_eq!(state.condition_of(0, at(1)), Condition::NeverSeen);
    pose(&mut state, at(10), 1.0);
    state.evaluate(&wire, at(20));
    assert_eq!(state.robots[0].condition, Condition::Tracked);
    // Pose older than 0.2 s: stale.
    state.evaluate(&wire, at(250));
    assert_eq!(state.robots[0].condition, Condition::Stale);
    // Nothing heard for 0.35 s: the link is down (it wins over a stale pose).
    state.evaluate(&wire, at(400));
    assert_eq!(state.robots[0].condition, Condition::LinkDown);
    // A reordered pose (older source time) does not revive it.
    state.robots[0].link.heard(at(500));
    pose(&mut state, at(500), 0.5);
    assert_eq!(state.counters.stale_poses, 1);
    pose(&mut state, at(500), 1.5);
    state.evaluate(&wire, at(510));
    assert_eq!(state.robots[0].condition, Condition::Tracked);
    let kinds: Vec<&EventKind> = state.events.events().iter().map(|e| &e.kind).collect();
    assert!(matches!(kinds[0], EventKind::Registered { .. }));
    assert_eq!(
        kinds[1..3],
        [
            &EventKind::Lost {
                condition: Condition::Stale
            },
            &EventKind::Lost {
                condition: Condition::LinkDown
            }
        ]
    );
    let EventKind::Recovered { after_s } = kinds[3] else {
        panic!("{kinds:?}")
    };
    assert!((after_s - 0.26).abs() < 1e-9);
}

#[test]
fn a_stalled_twin_stops_every_attached_robot_repeatedly() {
    let (mut state, bridge, robot) = setup();
    let wire = Wire { socket: &bridge };
    let t0 = Instant::now();
    let at = |ms| t0 + Duration::from_millis(ms);
    register(&mut state, &bridge, &robot, t0);
    pose(&mut state, t0, 1.0);
    received(&robot);
    state.armed = true;
    state.last_command_at = Some(t0);
    state.robots[0].link.heard(at(150));
    pose(&mut state, at(150), 2.0);
    state.evaluate(&wire, at(190));
    assert!(state.stalled_since.is_none());
    assert!(received(&robot).is_empty());
    state.evaluate(&wire, at(210));
    assert!(state.stalled_since.is_some());
    // Repeated at the command rate while the stall lasts.
    state.evaluate(&wire, at(230));
    state.evaluate(&wire, at(250));
    assert_eq!(
        received(&robot),
        [Command::StopAllRobots, Command::StopAllRobots]
    );
    assert!(matches!(
        state.events.events().last().unwrap().kind,
        EventKind::TwinStalled { .. }
    ));
}
