//! Dry runs: emulated physical robots (`gritsbot-emu` in-process) behind a real
//! bridge, over real UDP on loopback. Emulated robot `i` is the `i`-th robot given
//! (MAC [`gritsbot_emu::mac_for_index`]`(i)`), boots at its pose, registers with the
//! bridge, and its ground truth is the bridge's tracker feed.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};

use gritsbot_emu::{ChargerPad, Emulator, EmulatorConfig, PlantConfig, Pose2};

use crate::bridge::{Bridge, BridgeError};
use crate::config::{BridgeConfig, EmulatorSettings};
use crate::registry::Registry;

/// Where a socket bound to `addr` is reached from this host.
fn reachable(addr: SocketAddr) -> SocketAddr {
    if addr.ip().is_unspecified() {
        SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), addr.port())
    } else {
        addr
    }
}

impl Bridge {
    /// A bridge whose robots are emulated: one per `(id, [x_m, y_m, theta_rad])`,
    /// with the config's `[emulator]` settings (defaults if it has none). The
    /// config's registry is replaced by the emulator's.
    pub fn start_emulated(
        config: &BridgeConfig,
        robots: &[(u32, [f64; 3])],
    ) -> Result<Bridge, BridgeError> {
        let settings = config.emulator.clone().unwrap_or_default();
        let ids: Vec<u32> = robots.iter().map(|r| r.0).collect();
        let config = BridgeConfig {
            registry: Registry::for_emulator(&ids)?,
            ..config.clone()
        };
        let mut bridge = Bridge::start(&config)?;
        let poses = robots
            .iter()
            .map(|(_, p)| Pose2 {
                x_m: p[0],
                y_m: p[1],
                theta_rad: p[2],
            })
            .collect();
        bridge.emulator = Some(std::sync::Arc::new(Emulator::spawn(emulator_config(
            &settings,
            reachable(bridge.local_addr()),
            bridge.pose_addr().map(reachable),
            poses,
        ))?));
        Ok(bridge)
    }
}

fn emulator_config(
    s: &EmulatorSettings,
    server: SocketAddr,
    truth_to: Option<SocketAddr>,
    poses: Vec<Pose2>,
) -> EmulatorConfig {
    EmulatorConfig {
        robots: poses.len(),
        server,
        truth_to,
        poses,
        seed: s.seed,
        plant: PlantConfig {
            gap: s.gap,
            slip_std: s.slip_std,
            whole_steps: true,
        },
        tick_hz: s.tick_hz,
        initial_soc: s.initial_soc,
        chargers: s
            .chargers
            .iter()
            .map(|c| ChargerPad {
                x_m: c.position[0],
                y_m: c.position[1],
                radius_m: c.radius_m,
                faulty: c.faulty,
            })
            .collect(),
        ..EmulatorConfig::default()
    }
}
