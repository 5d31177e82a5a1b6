//! The bridge's settings: a TOML file, validated once into a [`BridgeConfig`].
//! Every table rejects unknown fields; errors name the file, line, column and field.
//! The format is documented in `hwbridge/README.md`.

use std::net::{Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::registry::{RawEntry, Registry, RegistryError};

/// The velocity and wheel limits sent to every robot when it registers (its firmware
/// boots with conservative ones: 0.1 m/s, 360 deg/s, 4 rev/s).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveLimits {
    /// msgType 4 `vMax` (m/s, at most 0.254).
    pub v_max_mps: f64,
    /// msgType 4 `wMax` (deg/s, at most 720: the motor board's unit).
    pub w_max_degps: f64,
    /// msgType 6 `rpsMax` (wheel rev/s, at most 8).
    pub rps_max: f64,
}

impl Default for DriveLimits {
    fn default() -> Self {
        Self {
            v_max_mps: 0.2,
            w_max_degps: 720.0,
            rps_max: 8.0,
        }
    }
}

/// When the bridge stops robots, and how it watches the link.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FailsafeLimits {
    /// A robot whose newest pose is older than this is lost (`Stale`) and stopped.
    pub pose_stale_s: f64,
    /// A robot not heard from (heartbeat, probe reply, status) for this long is lost
    /// (`LinkDown`) and stopped.
    pub link_timeout_s: f64,
    /// No command from the twin for this long: every robot is stopped.
    pub twin_stall_s: f64,
    /// Link probes (msgType 22, answered by every robot) per second and robot; they
    /// measure the round trip and detect a dead link faster than the 1 Hz heartbeat.
    /// 0 turns them off.
    pub probe_hz: f64,
    /// How long [`Bridge::wait_ready`](crate::Bridge::wait_ready) waits by default for
    /// every robot to register and be seen.
    pub ready_timeout_s: f64,
}

impl Default for FailsafeLimits {
    fn default() -> Self {
        Self {
            pose_stale_s: 0.2,
            link_timeout_s: 0.35,
            twin_stall_s: 0.2,
            probe_hz: 10.0,
            ready_timeout_s: 10.0,
        }
    }
}

/// Where physical robots' poses come from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, tag = "source", rename_all = "snake_case")]
pub enum PoseSettings {
    /// A motion-capture style UDP JSON feed in the tracker's
    /// `overhead_tracker/all_robot_pose_data` shape, received on `listen`.
    Tracker {
        /// Where the feed arrives.
        listen: SocketAddr,
    },
    /// Poses are pushed in-process (a camera tracker, tests) through a
    /// [`PoseSender`](crate::pose::PoseSender).
    Channel,
}

impl Default for PoseSettings {
    fn default() -> Self {
        PoseSettings::Tracker {
            listen: SocketAddr::from((Ipv4Addr::UNSPECIFIED, 5555)),
        }
    }
}

/// The network msgType 44 tells robots to join.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkSettings {
    /// Access point (`ap`); empty: stay on the current one.
    pub ssid: String,
    /// Passphrase (`pass`).
    pub passphrase: String,
    /// WiFi channel (`cha`), 1..=14.
    pub channel: Option<u8>,
}

impl Default for NetworkSettings {
    fn default() -> Self {
        Self {
            ssid: "robotarium".into(),
            passphrase: String::new(),
            channel: Some(6),
        }
    }
}

/// Emulated physical robots for a dry run (`gritsbot-emu` in-process): one per
/// physical robot of the scene, at its initial pose, their ground truth as the feed.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EmulatorSettings {
    /// Seed of the emulator's noise.
    pub seed: u64,
    /// The gap multipliers on `[x', y', theta']`.
    pub gap: [f64; 3],
    /// Relative wheel slip (std over 5 ms).
    pub slip_std: f64,
    /// Firmware polls and plant steps per second.
    pub tick_hz: f64,
    /// Every robot's state of charge at boot, 0..=1.
    pub initial_soc: f64,
    /// The arena's charging pads (`[[emulator.chargers]]`): a robot whose
    /// centre is within `radius_m` of a pad's `position` charges.
    pub chargers: Vec<EmulatedPad>,
}

/// A charging pad of the emulated arena.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmulatedPad {
    /// Its centre `[x_m, y_m]`.
    pub position: [f64; 2],
    /// How far off its centre a robot still charges (m).
    #[serde(default = "default_pad_radius")]
    pub radius_m: f64,
    /// A broken pad: a robot on it reports "charging failed" (default false).
    #[serde(default)]
    pub faulty: bool,
}

/// The twin's default pad alignment tolerance (m).
fn default_pad_radius() -> f64 {
    0.02
}

impl Default for EmulatorSettings {
    fn default() -> Self {
        Self {
            seed: 0,
            gap: gritsbot_emu::config::PAPER_GAP,
            slip_std: 0.02,
            tick_hz: 200.0,
            initial_soc: 1.0,
            chargers: Vec::new(),
        }
    }
}

/// Everything a [`Bridge`](crate::Bridge) needs, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// The robots. Empty with an emulator: one emulated robot per physical robot.
    pub registry: Registry,
    /// The bridge's UDP socket: registrations, heartbeats, replies arrive here.
    pub listen: SocketAddr,
    /// The `host` msgType 44 names (default: `listen`'s IP, loopback if unspecified).
    pub advertise_ip: Option<Ipv4Addr>,
    /// Whether `observe` blocks until each step is due in real time.
    pub pace: bool,
    /// The network the robots join.
    pub network: NetworkSettings,
    /// Limits sent on registration.
    pub limits: DriveLimits,
    /// The pose source.
    pub pose: PoseSettings,
    /// The failsafes' limits.
    pub failsafe: FailsafeLimits,
    /// Emulated robots instead of real ones.
    pub emulator: Option<EmulatorSettings>,
    /// Run the command path (the thread that starts the bridge and calls
    /// `command`, and the I/O thread) under `SCHED_FIFO` at this priority, 1 to
    /// 99 (`None`: normal priority). Refused without the right to; the events
    /// say so.
    pub realtime_priority: Option<u8>,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            registry: Registry::default(),
            listen: SocketAddr::from((Ipv4Addr::UNSPECIFIED, 4999)),
            advertise_ip: None,
            pace: true,
            network: NetworkSettings::default(),
            limits: DriveLimits::default(),
            pose: PoseSettings::default(),
            failsafe: FailsafeLimits::default(),
            emulator: None,
            realtime_priority: None,
        }
    }
}

/// A config that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{file}: cannot read the bridge config: {source}")]
    Io {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML of the right shape (the message names the line, column and field).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of range, or settings that contradict each other.
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// The field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The registry it names is invalid.
    #[error(transparent)]
    Registry(#[from] RegistryError),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    registry: Option<PathBuf>,
    #[serde(default)]
    robots: Vec<RawEntry>,
    listen: Option<SocketAddr>,
    advertise_ip: Option<Ipv4Addr>,
    pace: Option<bool>,
    #[serde(default)]
    network: NetworkSettings,
    #[serde(default)]
    limits: DriveLimits,
    #[serde(default)]
    pose: PoseSettings,
    #[serde(default)]
    failsafe: FailsafeLimits,
    emulator: Option<EmulatorSettings>,
    realtime_priority: Option<u8>,
}

impl BridgeConfig {
    /// Reads a config file; a `registry` path is relative to the file's folder.
    pub fn load(path: &Path) -> Result<BridgeConfig, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: file.clone(),
            source,
        })?;
        BridgeConfig::parse(&text, &file, path.parent().unwrap_or(Path::new(".")))
    }

    /// Parses a config's text; `file` names it in errors, `dir` resolves `registry`.
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<BridgeConfig, ConfigError> {
        let raw: RawConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        let invalid = |field, message: &str| ConfigError::Invalid {
            file: file.to_string(),
            field,
            message: message.to_string(),
        };
        let registry = match (raw.registry, raw.robots.is_empty()) {
            (Some(_), false) => {
                return Err(invalid(
                    "registry",
                    "give either a registry file or [[robots]] entries, not both",
                ));
            }
            (Some(p), true) => Registry::load(&dir.join(p))?,
            (None, _) => Registry::from_raw(raw.robots, file)?,
        };
        let d = BridgeConfig::default();
        let config = BridgeConfig {
            registry,
            listen: raw.listen.unwrap_or(d.listen),
            advertise_ip: raw.advertise_ip,
            pace: raw.pace.unwrap_or(d.pace),
            network: raw.network,
            limits: raw.limits,
            pose: raw.pose,
            failsafe: raw.failsafe,
            emulator: raw.emulator,
            realtime_priority: raw.realtime_priority,
        };
        config
            .validate()
            .map_err(|(field, message)| invalid(field, &message))?;
        Ok(config)
    }

    /// Checks every value; the first bad one is named.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((field, format!("{v} must be a finite number greater than 0")))
            }
        };
        if let Some(p) = self.realtime_priority
            && !(1..=99).contains(&p)
        {
            return Err((
                "realtime_priority",
                format!("{p} is not a SCHED_FIFO priority (1 to 99)"),
            ));
        }
        let l = &self.limits;
        positive("limits.v_max_mps", l.v_max_mps)?;
        positive("limits.w_max_degps", l.w_max_degps)?;
        positive("limits.rps_max", l.rps_max)?;
        let f = &self.failsafe;
        positive("failsafe.pose_stale_s", f.pose_stale_s)?;
        positive("failsafe.link_timeout_s", f.link_timeout_s)?;
        positive("failsafe.twin_stall_s", f.twin_stall_s)?;
        positive("failsafe.ready_timeout_s", f.ready_timeout_s)?;
        if !(f.probe_hz.is_finite() && f.probe_hz >= 0.0) {
            return Err(("failsafe.probe_hz", format!("{} must be >= 0", f.probe_hz)));
        }
        // The robot is heard at least once per probe period, or once per second (its
        // heartbeat) without probes; the timeout must span two such periods.
        let heard_every_s = if f.probe_hz > 0.0 {
            (1.0 / f.probe_hz).min(1.0)
        } else {
            1.0
        };
        if f.link_timeout_s < 2.0 * heard_every_s {
            return Err((
                "failsafe.link_timeout_s",
                format!(
                    "{} s is shorter than two periods between messages from a robot \
                     ({heard_every_s} s at probe_hz = {})",
                    f.link_timeout_s, f.probe_hz
                ),
            ));
        }
        if let Some(c) = self.network.channel
            && !(1..=14).contains(&c)
        {
            return Err(("network.channel", format!("{c} is not in 1..=14")));
        }
        if self.registry.is_empty() && self.emulator.is_none() {
            return Err((
                "robots",
                "no robots: name a registry, list [[robots]], or add an [emulator]".into(),
            ));
        }
        if self.emulator.is_some() && !matches!(self.pose, PoseSettings::Tracker { .. }) {
            return Err((
                "pose.source",
                "an [emulator] feeds its ground truth to a `tracker` pose source".into(),
            ));
        }
        Ok(())
    }

    /// The `host` msgType 44 names.
    #[must_use]
    pub fn host_ip(&self, bound: SocketAddr) -> Ipv4Addr {
        self.advertise_ip.unwrap_or(match bound.ip() {
            std::net::IpAddr::V4(ip) if !ip.is_unspecified() => ip,
            _ => Ipv4Addr::LOCALHOST,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<BridgeConfig, ConfigError> {
        BridgeConfig::parse(text, "b.toml", Path::new("."))
    }

    const ONE: &str = "[[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 1\n";

    #[test]
    fn defaults_fill_a_minimal_config() {
        let c = parse(ONE).unwrap();
        assert_eq!(c.registry.len(), 1);
        assert_eq!(c.failsafe, FailsafeLimits::default());
        assert_eq!(c.limits.v_max_mps, 0.2);
        assert_eq!(c.listen.port(), 4999);
        assert!(c.pace);
        assert_eq!(c.host_ip(c.listen), Ipv4Addr::LOCALHOST);
    }

    #[test]
    fn full_config_parses() {
        let c = parse(&format!(
            "listen = \"127.0.0.1:0\"\nadvertise_ip = \"10.0.0.2\"\npace = false\n{ONE}\
             [pose]\nsource = \"tracker\"\nlisten = \"127.0.0.1:0\"\n\
             [failsafe]\npose_stale_s = 0.3\nprobe_hz = 0\nlink_timeout_s = 2.5\n\
             [emulator]\nseed = 3\n\
             [[emulator.chargers]]\nposition = [-1.2, -0.9]\n\
             [[emulator.chargers]]\nposition = [-0.9, -0.9]\nradius_m = 0.03\nfaulty = true\n"
        ))
        .unwrap();
        assert!(!c.pace);
        assert_eq!(c.host_ip(c.listen), Ipv4Addr::new(10, 0, 0, 2));
        assert_eq!(c.failsafe.pose_stale_s, 0.3);
        let e = c.emulator.unwrap();
        assert_eq!(e.seed, 3);
        assert_eq!(
            e.chargers,
            [
                EmulatedPad {
                    position: [-1.2, -0.9],
                    radius_m: 0.02,
                    faulty: false
                },
                EmulatedPad {
                    position: [-0.9, -0.9],
                    radius_m: 0.03,
                    faulty: true
                }
            ]
        );
    }

    #[test]
    fn realtime_priority_is_a_fifo_priority() {
        assert_eq!(parse(ONE).unwrap().realtime_priority, None);
        let c = parse(&format!("realtime_priority = 20\n{ONE}")).unwrap();
        assert_eq!(c.realtime_priority, Some(20));
        for bad in ["0", "100"] {
            let e = parse(&format!("realtime_priority = {bad}\n{ONE}")).unwrap_err();
            assert!(e.to_string().contains("realtime_priority"), "{e}");
        }
    }

    #[test]
    fn bad_values_are_named() {
        let e = parse(&format!("{ONE}[failsafe]\npose_stale_s = -1\n")).unwrap_err();
        assert!(e.to_string().contains("failsafe.pose_stale_s"), "{e}");
        let e = parse(&format!("{ONE}[failsafe]\nprobe_hz = 0\n")).unwrap_err();
        assert!(e.to_string().contains("failsafe.link_timeout_s"), "{e}");
        let e = parse(&format!("{ONE}[failsafe]\nstall = 1\n")).unwrap_err();
        assert!(
            e.to_string().contains("stall") && e.to_string().contains("line"),
            "{e}"
        );
        let e = parse("").unwrap_err();
        assert!(e.to_string().contains("no robots"), "{e}");
        let e = parse(&format!("{ONE}[network]\nchannel = 15\n")).unwrap_err();
        assert!(e.to_string().contains("network.channel"), "{e}");
        let e = parse(&format!("{ONE}[pose]\nsource = \"channel\"\n[emulator]\n")).unwrap_err();
        assert!(e.to_string().contains("pose.source"), "{e}");
        let e = parse(&format!("registry = \"r.toml\"\n{ONE}")).unwrap_err();
        assert!(e.to_string().contains("not both"), "{e}");
    }
}
