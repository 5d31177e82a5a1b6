//! Shared by the bridge's tests: a fault-injecting UDP relay between the bridge and
//! emulated robots, a go-to controller, a hand-written control loop over the
//! bridge, and truth bookkeeping.
#![allow(dead_code)]

use std::collections::HashMap;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use gritsbot_emu::{Emulator, EmulatorConfig, Pose2};
use hwbridge::{Bridge, BridgeConfig, PoseSettings, Registry, RegistryEntry};

/// What the relay does to datagrams.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Where robots' datagrams go (the bridge); dropped until set.
    pub bridge: Option<SocketAddr>,
    /// Robots (by their socket address) whose traffic is dropped both ways.
    pub dead: Vec<SocketAddr>,
    /// Probability that a datagram towards the robots is dropped.
    pub loss_to_robot: f64,
    /// Datagrams towards the robots are held back by a uniform random delay in
    /// `0..reorder_s`, so they overtake each other.
    pub reorder_s: f64,
}

/// A UDP relay standing for the WiFi between the bridge and the robots: robots
/// send to its front socket (as the bridge's `send_to` port), it forwards through
/// one upstream socket per robot, so the bridge still sees one address per robot.
pub struct LinkProxy {
    front: SocketAddr,
    faults: Arc<Mutex<Faults>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

struct Held {
    due: Instant,
    to_robot: SocketAddr,
    bytes: Vec<u8>,
}

/// xorshift64*: a tiny seeded generator for fault draws.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

impl LinkProxy {
    /// A relay; set `Faults::bridge` to connect it.
    pub fn spawn(seed: u64) -> LinkProxy {
        let front = UdpSocket::bind("127.0.0.1:0").unwrap();
        front.set_nonblocking(true).unwrap();
        let addr = front.local_addr().unwrap();
        let faults = Arc::new(Mutex::new(Faults::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (f, s) = (Arc::clone(&faults), Arc::clone(&stop));
        let thread = std::thread::spawn(move || relay(front, &f, &s, seed));
        LinkProxy {
            front: addr,
            faults,
            stop,
            thread: Some(thread),
        }
    }

    /// Where robots send (the emulator's `server`, the registry's `send_to`).
    pub fn front(&self) -> SocketAddr {
        self.front
    }

    /// Changes the faults.
    pub fn set(&self, f: impl FnOnce(&mut Faults)) {
        f(&mut self.faults.lock().unwrap());
    }
}

impl Drop for LinkProxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn relay(front: UdpSocket, faults: &Mutex<Faults>, stop: &AtomicBool, seed: u64) {
    let mut upstream: HashMap<SocketAddr, UdpSocket> = HashMap::new();
    let mut held: Vec<Held> = Vec::new();
    let mut rng = Rng(seed | 1);
    let mut buf = vec![0u8; 65_536];
    while !stop.load(Ordering::Relaxed) {
        let f = faults.lock().unwrap().clone();
        let mut idle = true;
        // Robots -> bridge.
        while let Ok((n, robot)) = front.recv_from(&mut buf) {
            idle = false;
            let Some(bridge) = f.bridge.filter(|_| !f.dead.contains(&robot)) else {
                continue;
            };
            let up = upstream.entry(robot).or_insert_with(|| {
                let s = UdpSocket::bind("127.0.0.1:0").unwrap();
                s.set_nonblocking(true).unwrap();
                s
            });
            let _ = up.send_to(&buf[..n], bridge);
        }
        // Bridge -> robots, with loss and reordering.
        let now = Instant::now();
        for (robot, up) in &upstream {
            while let Ok((n, _)) = up.recv_from(&mut buf) {
                idle = false;
                if f.dead.contains(robot) || rng.uniform() < f.loss_to_robot {
                    continue;
                }
                let delay = Duration::from_secs_f64(rng.uniform() * f.reorder_s);
                held.push(Held {
                    due: now + delay,
                    to_robot: *robot,
                    bytes: buf[..n].to_vec(),
                });
            }
        }
        let now = Instant::now();
        held.retain(|h| {
            if h.due > now {
                return true;
            }
            let _ = front.send_to(&h.bytes, h.to_robot);
            false
        });
        if idle {
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

/// Every robot's true pose, sampled about once per millisecond by a thread, with
/// the emulator's time.
pub fn sample_truth(emu: &Emulator, stop: &AtomicBool) -> Vec<(f64, Vec<[f64; 3]>)> {
    let mut out: Vec<(f64, Vec<[f64; 3]>)> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let f = emu.truth();
        if out.last().is_none_or(|l| l.0 < f.t_secs) {
            out.push((
                f.t_secs,
                f.robots
                    .iter()
                    .map(|s| [s.x_m, s.y_m, s.theta_rad])
                    .collect(),
            ));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    out
}

/// The emulator time at which robot `id` last moved in `(from_s, to_s)` of a
/// sampled run.
pub fn last_moved_s(samples: &[(f64, Vec<[f64; 3]>)], id: usize, from_s: f64, to_s: f64) -> f64 {
    let mut moved = from_s;
    for w in samples.windows(2) {
        if w[1].0 > from_s && w[1].0 <= to_s && w[1].1[id] != w[0].1[id] {
            moved = w[1].0;
        }
    }
    moved
}

/// A bridge config for tests: ephemeral ports, tracker feed on loopback.
pub fn test_config(registry: Registry) -> BridgeConfig {
    BridgeConfig {
        registry,
        listen: "127.0.0.1:0".parse().unwrap(),
        pose: PoseSettings::Tracker {
            listen: "127.0.0.1:0".parse().unwrap(),
        },
        ..BridgeConfig::default()
    }
}

/// Emulated robots `i` = scene ids `ids[i]` at `poses`, registering with `server`,
/// streaming ground truth to `truth_to`; no slip so runs are repeatable.
pub fn emulator(
    n: usize,
    server: SocketAddr,
    truth_to: Option<SocketAddr>,
    poses: &[[f64; 3]],
) -> Emulator {
    Emulator::spawn(EmulatorConfig {
        robots: n,
        server,
        truth_to,
        poses: poses
            .iter()
            .map(|p| Pose2 {
                x_m: p[0],
                y_m: p[1],
                theta_rad: p[2],
            })
            .collect(),
        seed: 11,
        ..EmulatorConfig::default()
    })
    .unwrap()
}

/// A registry for an emulator's robots with scene ids `ids`, optionally telling
/// them to send to `send_to` (a relay) instead of the bridge.
pub fn registry(ids: &[u32], send_to: Option<u16>) -> Registry {
    Registry::new(
        ids.iter()
            .enumerate()
            .map(|(i, &id)| RegistryEntry {
                mac: gritsbot_emu::mac_for_index(i),
                id,
                send_to_port: send_to,
                receive_on_port: 4998,
            })
            .collect(),
    )
    .unwrap()
}

/// The testbed's unicycle go-to law, saturated at `v_max_mps`.
pub fn go_to(pose: [f64; 3], goal: [f64; 2], v_max_mps: f64) -> [f64; 2] {
    let (dx, dy) = (goal[0] - pose[0], goal[1] - pose[1]);
    let d = dx.hypot(dy);
    if d < 0.01 {
        return [0.0, 0.0];
    }
    let err = twin_control::wrap_angle(dy.atan2(dx) - pose[2]);
    let v = (0.8 * d * err.cos()).clamp(0.0, v_max_mps);
    [v, 3.0 * err]
}

/// One step of a hand-written control loop at `dt_s` over the bridge (what the twin
/// does through `Fleet`): observe, go to each goal, command.
pub fn drive_step(
    bridge: &mut Bridge,
    step: u64,
    dt_s: f64,
    goals: &[[f64; 2]],
) -> Vec<hwbridge::Observed> {
    let observed = bridge.observe(step as f64 * dt_s);
    let commands: Vec<[f64; 2]> = observed
        .iter()
        .zip(goals)
        .map(|(o, g)| match (o.condition.is_tracked(), o.pose) {
            (true, Some(p)) => go_to(p, *g, 0.15),
            _ => [0.0, 0.0],
        })
        .collect();
    bridge.command(step, &commands);
    observed
}

/// Robot `id`'s true pose now.
pub fn truth(emu: &Emulator, id: usize) -> [f64; 3] {
    let s = *emu.truth().get(id).unwrap();
    [s.x_m, s.y_m, s.theta_rad]
}

/// A relay the bridge's registry points the robots at, and the bridge.
pub fn bridge_behind_relay(ids: &[u32], seed: u64) -> (LinkProxy, Bridge) {
    let proxy = LinkProxy::spawn(seed);
    let bridge = Bridge::start(&test_config(registry(ids, Some(proxy.front().port())))).unwrap();
    let to = bridge.local_addr();
    proxy.set(|f| f.bridge = Some(to));
    (proxy, bridge)
}
