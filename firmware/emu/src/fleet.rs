//! N emulated robots stepped together in simulated time.
//!
//! One [`Fleet::step`] runs, for every robot: **plant** (move the body for `dt` at the
//! wheel speeds the steppers ran), **power** (battery and motor temperatures over
//! `dt`, brown-out or power-up), then advances the clock and runs **firmware** (one
//! poll of the real state machine, which reads the radio and commands the motors).
//! The fleet never reads the wall clock: [`Emulator`](crate::Emulator) calls it at
//! real-time pace, tests may call it as fast as they like. Between steps,
//! [`Fleet::serve`] lets one robot react at once (plant and power up to that moment,
//! then a firmware poll): the emulator does so when a datagram reaches a robot.

use std::net::SocketAddr;

use firmware::battery::{LipoModel, load};
use firmware::hal::{ChargerStatus, Motors, Peripherals};
use firmware::motor::WheelRps;
use firmware::time::{Duration, Instant};
use firmware::{Config, Counters, MacAddress, Robot};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::board::{EmuBattery, EmuBoard, EmuClock, EmuLeds, EmuMotors, UdpRadio};
use crate::config::{ConfigError, EmulatorConfig, mac_for_index};
use crate::plant::Plant;
use crate::truth::{TruthFrame, TruthSample};

/// Why the emulator could not start.
#[derive(Debug, thiserror::Error)]
pub enum EmuError {
    /// A setting is invalid.
    #[error("invalid emulator config: {0}")]
    Config(#[from] ConfigError),
    /// A socket could not be bound or configured.
    #[error("robot {robot}: cannot bind a UDP socket on {ip}: {source}")]
    Bind {
        /// Which robot.
        robot: usize,
        /// The IP it tried.
        ip: std::net::Ipv4Addr,
        /// Why.
        source: std::io::Error,
    },
    /// The ground-truth socket could not be bound.
    #[error("cannot bind the ground-truth socket: {0}")]
    Truth(std::io::Error),
    /// The robots' thread could not be started.
    #[error("cannot start the emulator thread: {0}")]
    Thread(std::io::Error),
}

/// Who a robot is and where it listens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotInfo {
    /// Index: the ground truth's key.
    pub id: usize,
    /// Its MAC address.
    pub mac: MacAddress,
    /// Its socket: where its datagrams come from and where commands go.
    pub addr: SocketAddr,
}

struct EmuRobot {
    info: RobotInfo,
    firmware: Robot<EmuBoard>,
    plant: Plant,
    powered: bool,
    /// Its software is frozen (an injected fault): the firmware does not run,
    /// so it neither answers nor sends, and the steppers get no pulses.
    frozen: bool,
    /// How far its body, power and clock have been simulated: the fleet's time,
    /// or later after [`Fleet::serve`].
    at: Instant,
    /// When a firmware poll last changed its drive.
    drive_changed_at: Option<Instant>,
}

impl EmuRobot {
    /// **plant** and **power** from `self.at` to `to` (nothing if `to` is not later),
    /// then the clock reads `self.at`.
    fn advance_to(&mut self, to: Instant, chargers: &[crate::config::ChargerPad]) {
        let dt = to.saturating_since(self.at);
        self.at = self.at.max(to);
        let io = self.firmware.peripherals_mut();
        let running = if self.powered && !self.frozen {
            io.motors.running()
        } else {
            WheelRps::STOP
        };
        // plant
        self.plant.step(dt, running);
        // power
        io.motors.step_thermal(dt);
        let p = self.plant.pose();
        let pad = chargers
            .iter()
            .find(|c| (p.x_m - c.x_m).hypot(p.y_m - c.y_m) <= c.radius_m);
        let on_pad = pad.is_some();
        let asleep = self.firmware.is_asleep();
        let io = self.firmware.peripherals_mut();
        let load_amps = if self.powered {
            load::robot_load_amps(running, asleep)
        } else {
            0.0
        };
        // A broken pad's charger reports its fault while the robot is on it
        // (the model latches it until the robot leaves).
        io.battery.model.set_fault(pad.is_some_and(|c| c.faulty));
        io.battery.model.step(dt, load_amps, on_pad);
        io.battery.load_amps = load_amps;
        io.clock.now = self.at;
        let depleted = io.battery.model.is_depleted();
        if self.powered && depleted {
            self.powered = false;
            io.motors.set_wheel_rps(WheelRps::STOP);
        } else if !self.powered && !depleted {
            self.powered = true;
            self.firmware.reboot();
        }
    }

    /// **firmware**: one poll of the state machine (a robot without power, or
    /// frozen, only loses what its radio heard).
    fn poll_firmware(&mut self) {
        if self.powered && !self.frozen {
            let drive = self.firmware.drive();
            self.firmware.poll();
            if self.firmware.drive() != drive {
                self.drive_changed_at = Some(self.at);
            }
        } else {
            self.firmware.peripherals_mut().radio.drain();
        }
    }
}

/// The robots, their bodies and the simulated clock.
pub struct Fleet {
    robots: Vec<EmuRobot>,
    config: EmulatorConfig,
    now: Instant,
}

impl Fleet {
    /// Validates `config`, binds one socket per robot and boots every robot.
    pub fn new(config: EmulatorConfig) -> Result<Fleet, EmuError> {
        config.validate()?;
        let mut robots = Vec::with_capacity(config.robots);
        for id in 0..config.robots {
            let mac = mac_for_index(id);
            let bind_err = |source| EmuError::Bind {
                robot: id,
                ip: config.bind_ip,
                source,
            };
            let radio = UdpRadio::bind(config.bind_ip, mac, config.server).map_err(bind_err)?;
            let addr = radio.local_addr().map_err(bind_err)?;
            let io = Peripherals {
                radio,
                motors: EmuMotors::new(!config.plant.whole_steps),
                battery: EmuBattery {
                    model: LipoModel::new(config.initial_soc as f32),
                    load_amps: 0.0,
                },
                leds: EmuLeds::default(),
                clock: EmuClock::default(),
            };
            let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
            rng.set_stream(id as u64);
            robots.push(EmuRobot {
                info: RobotInfo { id, mac, addr },
                firmware: Robot::new(io, Config::default()),
                plant: Plant::new(config.initial_pose(id), config.plant, rng),
                powered: config.initial_soc > 0.0,
                frozen: false,
                at: Instant::ZERO,
                drive_changed_at: None,
            });
        }
        Ok(Fleet {
            robots,
            config,
            now: Instant::ZERO,
        })
    }

    /// The settings it runs with.
    pub fn config(&self) -> &EmulatorConfig {
        &self.config
    }

    /// Simulated time since start.
    pub fn now(&self) -> Instant {
        self.now
    }

    /// Every robot's id, MAC and address, by id.
    pub fn robots(&self) -> Vec<RobotInfo> {
        self.robots.iter().map(|r| r.info).collect()
    }

    /// Every robot's firmware counters, by id.
    pub fn counters(&self) -> Vec<Counters> {
        self.robots.iter().map(|r| *r.firmware.counters()).collect()
    }

    /// When each robot's drive (what its firmware drives the wheels by: a velocity,
    /// wheel speeds, a target pose, stopped) last changed, by id; `None` if it has
    /// not changed since the fleet started.
    pub fn drive_changes(&self) -> Vec<Option<Instant>> {
        self.robots.iter().map(|r| r.drive_changed_at).collect()
    }

    /// Robot `id`'s firmware, to inspect its state.
    pub fn firmware(&self, id: usize) -> Option<&Robot<EmuBoard>> {
        self.robots.get(id).map(|r| &r.firmware)
    }

    /// Where every robot really is, now.
    pub fn truth(&self) -> TruthFrame {
        TruthFrame {
            t_secs: self.now.as_secs_f64(),
            robots: self
                .robots
                .iter()
                .map(|r| {
                    let p = r.plant.pose();
                    let model = &r.firmware.peripherals().battery.model;
                    TruthSample {
                        id: r.info.id,
                        mac: r.info.mac,
                        x_m: p.x_m,
                        y_m: p.y_m,
                        theta_rad: p.theta_rad,
                        power_data_volts: model.terminal_volts() as f64,
                        charging: model.charger() == ChargerStatus::Charging,
                    }
                })
                .collect(),
        }
    }

    /// Advances every robot by `dt`: plant, power, then firmware.
    pub fn step(&mut self, dt: Duration) {
        self.now += dt;
        let now = self.now;
        for r in &mut self.robots {
            r.advance_to(now, &self.config.chargers);
            r.poll_firmware();
        }
    }

    /// Robot `id` reacts now, between steps: its body and power are brought to `now`
    /// (no further than the fleet's next step will take them) and its firmware polls,
    /// as the real firmware's loop does when a datagram comes in. Returns whether
    /// the robot's radio may still hold datagrams (a poll reads at most
    /// [`firmware::robot::MAX_DATAGRAMS_PER_POLL`]); false for an unknown `id`.
    pub fn serve(&mut self, id: usize, now: Instant) -> bool {
        let Some(r) = self.robots.get_mut(id) else {
            return false;
        };
        r.firmware.peripherals_mut().radio.readable();
        r.advance_to(now, &self.config.chargers);
        r.poll_firmware();
        !r.firmware.peripherals().radio.drained()
    }

    /// Freezes robot `id`'s software (`true`: from now on it neither answers
    /// nor drives), or has an operator power-cycle a frozen robot (`false`:
    /// its firmware reboots and registers again). False for an unknown `id`.
    pub fn set_frozen(&mut self, id: usize, frozen: bool) -> bool {
        let Some(r) = self.robots.get_mut(id) else {
            return false;
        };
        if frozen {
            // No more step pulses: the wheels stand, and stand after the reboot.
            r.firmware
                .peripherals_mut()
                .motors
                .set_wheel_rps(WheelRps::STOP);
        } else if r.frozen {
            r.firmware.reboot();
        }
        r.frozen = frozen;
        true
    }

    /// Whether robot `id`'s software is frozen.
    pub fn is_frozen(&self, id: usize) -> bool {
        self.robots.get(id).is_some_and(|r| r.frozen)
    }

    /// Splits the fleet into `parts` fleets (at least one) of consecutive robots, as
    /// even as can be, each with the same settings and clock: one per thread of the
    /// emulator. A part's robots keep their ids and MACs but are indexed from 0 in
    /// its methods.
    pub(crate) fn split(self, parts: usize) -> Vec<Fleet> {
        let parts = parts.clamp(1, self.robots.len().max(1));
        let (base, extra) = (self.robots.len() / parts, self.robots.len() % parts);
        let mut robots = self.robots.into_iter();
        (0..parts)
            .map(|i| Fleet {
                robots: robots
                    .by_ref()
                    .take(base + usize::from(i < extra))
                    .collect(),
                config: self.config.clone(),
                now: self.now,
            })
            .collect()
    }

    /// Every robot's radio, by id (the emulator waits on their sockets).
    pub(crate) fn radios_mut(&mut self) -> impl Iterator<Item = &mut UdpRadio> {
        self.robots
            .iter_mut()
            .map(|r| &mut r.firmware.peripherals_mut().radio)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_into_even_consecutive_parts() {
        let fleet = Fleet::new(EmulatorConfig {
            robots: 7,
            ..EmulatorConfig::default()
        })
        .unwrap();
        let parts = fleet.split(3);
        let ids: Vec<Vec<usize>> = parts
            .iter()
            .map(|p| p.robots().iter().map(|r| r.id).collect())
            .collect();
        assert_eq!(ids, [vec![0, 1, 2], vec![3, 4], vec![5, 6]]);
        let one = Fleet::new(EmulatorConfig::default()).unwrap().split(4);
        assert_eq!(one.len(), 1);
    }
}
