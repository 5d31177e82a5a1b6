//! The state's reactions under a test's clock: registration answers, conditions
//! and their events, the stall failsafe. What the state queues to send is read back
//! from its outbox with the firmware's own codec.

use std::net::SocketAddr;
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

/// Where the robot's datagrams come from.
const ROBOT: &str = "127.0.0.1:40005";

fn setup() -> State {
    let mac: MacAddress = MAC.parse().unwrap();
    let mut state = setup_with(vec![RegistryEntry {
        mac,
        id: 9,
        send_to_port: Some(6001),
        receive_on_port: 6002,
    }]);
    state.robots[0].attached = true;
    state
}

fn setup_with(entries: Vec<RegistryEntry>) -> State {
    let registry = Registry::new(entries).unwrap();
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
    State::new(
        &registry,
        FailsafeLimits::default(),
        DriveLimits::default(),
        host,
    )
}

/// What the state queued since the last call, all of it for the robot.
fn received(state: &mut State) -> Vec<Command> {
    let robot: SocketAddr = ROBOT.parse().unwrap();
    let outbox = std::mem::take(&mut state.outbox);
    outbox
        .datagrams()
        .map(|(to, bytes)| {
            assert_eq!(to, robot);
            Command::parse(&bytes.unwrap()).unwrap()
        })
        .collect()
}

fn register(state: &mut State, now: Instant) {
    let from = ROBOT.parse().unwrap();
    state.handle_datagram(format!("{{\"MAC\": \"{MAC}\"}}").as_bytes(), from, now);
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
    let mut state = setup();
    register(&mut state, Instant::now());
    let got = received(&mut state);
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
    let mut state = setup();
    let t0 = Instant::now();
    let at = |ms| t0 + Duration::from_millis(ms);
    assert_eq!(state.condition_of(0, t0), Condition::Unregistered);
    register(&mut state, t0);
    assert_eq!(state.condition_of(0, at(1)), Condition::NeverSeen);
    pose(&mut state, at(10), 1.0);
    state.evaluate(at(20));
    assert_eq!(state.robots[0].condition, Condition::Tracked);
    // Pose older than 0.2 s: stale.
    state.evaluate(at(250));
    assert_eq!(state.robots[0].condition, Condition::Stale);
    // Nothing heard for 0.35 s: the link is down (it wins over a stale pose).
    state.evaluate(at(400));
    assert_eq!(state.robots[0].condition, Condition::LinkDown);
    // A reordered pose (older source time) does not revive it.
    state.robots[0].link.heard(at(500));
    pose(&mut state, at(500), 0.5);
    assert_eq!(state.counters.stale_poses, 1);
    pose(&mut state, at(500), 1.5);
    state.evaluate(at(510));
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
    let mut state = setup();
    let t0 = Instant::now();
    let at = |ms| t0 + Duration::from_millis(ms);
    register(&mut state, t0);
    pose(&mut state, t0, 1.0);
    received(&mut state);
    state.armed = true;
    state.last_command_at = Some(t0);
    state.robots[0].link.heard(at(150));
    pose(&mut state, at(150), 2.0);
    state.evaluate(at(190));
    assert!(state.stalled_since.is_none());
    assert!(received(&mut state).is_empty());
    state.evaluate(at(210));
    assert!(state.stalled_since.is_some());
    // Repeated at the command rate while the stall lasts.
    state.evaluate(at(230));
    state.evaluate(at(250));
    assert_eq!(
        received(&mut state),
        [Command::StopAllRobots, Command::StopAllRobots]
    );
    assert!(matches!(
        state.events.events().last().unwrap().kind,
        EventKind::TwinStalled { .. }
    ));
}

#[test]
fn a_step_sends_the_commands_and_the_probes_follow_them() {
    let entry = |i: u8| RegistryEntry {
        mac: MacAddress([0x02, 0x47, 0x52, 0, 0, i]),
        id: u32::from(i),
        send_to_port: None,
        receive_on_port: 4998,
    };
    let mut state = setup_with(vec![entry(0), entry(1), entry(2)]);
    let t0 = Instant::now();
    let at = |ms| t0 + Duration::from_millis(ms);
    let addr = |i: u16| -> SocketAddr { format!("127.0.0.1:{}", 41000 + i).parse().unwrap() };
    for i in 0..3u16 {
        state.robots[usize::from(i)].attached = true;
        let mac = state.robots[usize::from(i)].entry.mac;
        state.handle_datagram(format!("{{\"MAC\": \"{mac}\"}}").as_bytes(), addr(i), t0);
        state.offer_poses(&[PoseObservation {
            key: PoseKey::Id(u32::from(i)),
            pose: [0.0; 3],
            source_time_s: None,
            received_at: t0,
        }]);
    }
    // Robot 1 has no pose: it is not tracked and gets a stop.
    state.robots[1].pose = None;
    std::mem::take(&mut state.outbox);
    // Registered robots' probes are spread over a probe period by index.
    let period_s = 1.0 / state.failsafe.probe_hz;
    for i in 0..3 {
        let phase = Duration::from_secs_f64(i as f64 / 3.0 * period_s);
        assert_eq!(state.robots[i].next_probe_at, Some(t0 + phase));
    }
    // Here robots 1 and 2 are due, robot 0 only after the step's probes go.
    state.robots[0].next_probe_at = Some(at(10));
    state.robots[1].next_probe_at = Some(t0);
    state.robots[2].next_probe_at = Some(t0);
    let sent = |state: &mut State| -> Vec<(SocketAddr, Command)> {
        std::mem::take(&mut state.outbox)
            .datagrams()
            .map(|(to, bytes)| (to, Command::parse(&bytes.unwrap()).unwrap()))
            .collect()
    };
    state.command_step(1, &[2, 1, 0], &[[0.1, 0.5], [0.2, 0.0]], at(1));
    let v = |v_mps, w_radps| Command::SetVelocities { v_mps, w_radps };
    // The commands alone.
    assert_eq!(
        sent(&mut state),
        [
            (addr(2), v(0.1, 0.5)),
            (addr(1), Command::StopAllRobots),
            // No third command: zero velocity.
            (addr(0), v(0.0, 0.0)),
        ]
    );
    assert_eq!(state.robots[2].link.commands_sent, 1);
    assert_eq!(state.robots[1].link.stops_sent, 1);
    // The probes that are due follow PROBES_AFTER_COMMANDS later, once.
    let window = at(1) + PROBES_AFTER_COMMANDS;
    assert_eq!(state.probes_after_commands_at, Some(window));
    let late = window + Duration::from_millis(3);
    state.send_probes_after_commands(late);
    assert_eq!(
        sent(&mut state),
        [
            (addr(1), Command::GetBattVolt),
            (addr(2), Command::GetBattVolt),
        ]
    );
    assert_eq!(state.probes_after_commands_at, None);
    state.send_probes_after_commands(late);
    assert!(state.outbox.is_empty(), "sent once per step");
    // Timed from when they went; the next is due a period after the window, not
    // after the late wake-up (the cadence follows the steps).
    assert_eq!(state.robots[2].link.probes_sent, 1);
    let period = Duration::from_secs_f64(1.0 / state.failsafe.probe_hz - 0.003);
    assert_eq!(state.robots[2].next_probe_at, Some(window + period));
    // An older step is dropped and counted, and brings no probes.
    state.command_step(1, &[2, 1, 0], &[], at(2));
    assert!(state.outbox.is_empty());
    assert_eq!(state.counters.stale_commands, 1);
    assert_eq!(state.probes_after_commands_at, None);
}
