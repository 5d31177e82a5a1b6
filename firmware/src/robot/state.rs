//! The robot's state and its poll loop.
//!
//! One [`Robot::poll`] runs these stages, in order, against the time the board's clock
//! reads at its start:
//!
//! 1. **sleep**: while in deep sleep, discard whatever the radio hears; wake (reboot)
//!    when the sleep is over.
//! 2. **receive**: take up to [`MAX_DATAGRAMS_PER_POLL`] datagrams and act on them.
//! 3. **watchdog**: stop if no valid message came from the server for 500 ms.
//! 4. **actuate**: dead-reckon from what the wheels ran, turn the drive mode into
//!    wheel speeds under the limits, command the motors if that changed.
//! 5. **battery**: read the gauge, send status messages on changes.
//! 6. **announce**: broadcast the registration once per second while unregistered,
//!    send the heartbeat once per second once registered.

use crate::battery::BatteryMonitor;
use crate::counters::{Counters, bump};
use crate::hal::{Battery, Board, Clock, Motors, Peripherals, Radio, Rgb};
use crate::mac::MacAddress;
use crate::motor::{self, Limits, WheelRps};
use crate::pose::{self, Odometry, Pose, Steer};
use crate::protocol::{Command, HostConfig, MAX_DATAGRAM_LEN, ParseError, Report, Text};
use crate::time::{Duration, Instant};

/// The robot stops when no valid message arrived for this long.
pub const WATCHDOG_TIMEOUT: Duration = Duration::from_millis(500);
/// Period of the heartbeat (msgType 97).
pub const HEARTBEAT_PERIOD: Duration = Duration::from_secs(1);
/// Period of the registration broadcast while unregistered.
pub const REGISTRATION_PERIOD: Duration = Duration::from_secs(1);
/// Error replies are sent at most this often; the rest are only counted.
pub const ERROR_REPLY_INTERVAL: Duration = Duration::from_millis(200);
/// Most datagrams handled in one poll, so a flood cannot starve the other stages.
pub const MAX_DATAGRAMS_PER_POLL: usize = 16;
/// Longest deep sleep: the ESP8266's 32-bit microsecond timer (about 71.6 minutes).
pub const MAX_SLEEP: Duration = Duration::from_micros(u32::MAX as u64);
/// Port the registration broadcast goes to (the firmware's default outgoing port).
pub const DEFAULT_SERVER_PORT: u16 = 4999;
/// The firmware's default incoming port, until msgType 44 names another.
pub const DEFAULT_LISTEN_PORT: u16 = 4998;

/// How the robot is moving.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Wheels stopped.
    Stopped,
    /// Following a body velocity (msgType 3).
    Velocity {
        /// m/s.
        v_mps: f32,
        /// rad/s.
        w_radps: f32,
    },
    /// Following wheel speeds (msgType 5).
    Wheels(WheelRps),
    /// Driving to a pose with the onboard controller (msgType 2).
    ToPose(Pose),
}

/// Settings fixed at boot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Config {
    /// Limits after boot (the firmware's conservative defaults unless changed).
    pub limits: Limits,
}

/// The GRITSBot firmware's state machine, generic over the board it runs on.
pub struct Robot<B: Board> {
    pub(super) io: Peripherals<B>,
    pub(super) config: Config,
    pub(super) counters: Counters,
    pub(super) s: State,
}

/// Everything a reboot resets.
pub(super) struct State {
    pub(super) limits: Limits,
    pub(super) server: Option<HostConfig>,
    pub(super) drive: Drive,
    pub(super) wheels_sent: Option<WheelRps>,
    pub(super) led: Rgb,
    pub(super) last_command_at: Option<Instant>,
    pub(super) last_poll_at: Option<Instant>,
    pub(super) next_broadcast_at: Instant,
    pub(super) next_heartbeat_at: Instant,
    pub(super) window_start_at: Instant,
    pub(super) window_messages: u32,
    pub(super) next_error_at: Instant,
    pub(super) asleep_until: Option<Instant>,
    pub(super) odometry: Odometry,
    pub(super) battery: BatteryMonitor,
}

impl State {
    fn boot(now: Instant, config: &Config) -> Self {
        Self {
            limits: config.limits,
            server: None,
            drive: Drive::Stopped,
            wheels_sent: None,
            led: Rgb::default(),
            last_command_at: None,
            last_poll_at: None,
            next_broadcast_at: now,
            next_heartbeat_at: now,
            window_start_at: now,
            window_messages: 0,
            next_error_at: now,
            asleep_until: None,
            odometry: Odometry::default(),
            battery: BatteryMonitor::default(),
        }
    }
}

impl<B: Board> Robot<B> {
    /// A freshly booted robot: unregistered, stopped, default limits.
    pub fn new(io: Peripherals<B>, config: Config) -> Self {
        let now = io.clock.now();
        Self {
            io,
            config,
            counters: Counters::default(),
            s: State::boot(now, &config),
        }
    }

    /// Runs one iteration of the firmware loop (see the module docs for its stages).
    /// Call it often: every few milliseconds.
    pub fn poll(&mut self) {
        let now = self.io.clock.now();
        if let Some(wake_at) = self.s.asleep_until {
            self.discard_pending();
            if now < wake_at {
                return;
            }
            self.reboot();
        }
        self.receive(now);
        self.watchdog(now);
        self.actuate(now);
        self.monitor_battery();
        self.announce(now);
    }

    /// Restarts the firmware as after a reset (deep sleep ends this way on the
    /// ESP8266): unregistered, stopped, default limits, pose estimate at the origin.
    /// The counters are kept, as diagnostics of the whole run.
    pub fn reboot(&mut self) {
        let now = self.io.clock.now();
        self.s = State::boot(now, &self.config);
    }

    fn discard_pending(&mut self) {
        let mut buf = [0u8; 1];
        for _ in 0..MAX_DATAGRAMS_PER_POLL {
            if self.io.radio.recv(&mut buf).is_none() {
                break;
            }
            bump(&mut self.counters.datagrams);
            bump(&mut self.counters.asleep);
        }
    }

    fn receive(&mut self, now: Instant) {
        let mut buf = [0u8; MAX_DATAGRAM_LEN];
        for _ in 0..MAX_DATAGRAMS_PER_POLL {
            let Some(datagram) = self.io.radio.recv(&mut buf) else {
                break;
            };
            bump(&mut self.counters.datagrams);
            let parsed = match buf.get(..datagram.len) {
                Some(bytes) => Command::parse(bytes),
                None => Err(ParseError::Oversized),
            };
            match parsed {
                Ok(command) => self.accept(now, datagram.from, command),
                Err(e) => self.reject(now, datagram.from, e, datagram.len),
            }
            if self.s.asleep_until.is_some() {
                // A deep-sleep command: the radio goes off now.
                break;
            }
        }
    }

    fn watchdog(&mut self, now: Instant) {
        if self.s.drive == Drive::Stopped {
            return;
        }
        let silent = match self.s.last_command_at {
            Some(t) => now - t >= WATCHDOG_TIMEOUT,
            None => true,
        };
        if silent {
            self.s.drive = Drive::Stopped;
            bump(&mut self.counters.watchdog_stops);
        }
    }

    fn actuate(&mut self, now: Instant) {
        let telemetry = self.io.motors.telemetry();
        if let Some(last) = self.s.last_poll_at {
            self.s.odometry.advance(telemetry.rps, now - last);
        }
        self.s.last_poll_at = Some(now);
        let wheels = match self.s.drive {
            Drive::Stopped => WheelRps::STOP,
            Drive::Velocity { v_mps, w_radps } => motor::drive(v_mps, w_radps, &self.s.limits),
            Drive::Wheels(rps) => motor::scale_jointly(rps, self.s.limits.rps_max),
            Drive::ToPose(target) => match pose::steer_to(self.s.odometry.pose(), target) {
                Steer::Drive { v_mps, w_radps } => motor::drive(v_mps, w_radps, &self.s.limits),
                Steer::Arrived => {
                    self.s.drive = Drive::Stopped;
                    self.send_status(Text::new("at target", None));
                    WheelRps::STOP
                }
            },
        };
        self.set_wheels(wheels);
    }

    pub(super) fn set_wheels(&mut self, wheels: WheelRps) {
        if self.s.wheels_sent != Some(wheels) {
            self.io.motors.set_wheel_rps(wheels);
            self.s.wheels_sent = Some(wheels);
        }
    }

    fn monitor_battery(&mut self) {
        let reading = self.io.battery.read();
        for event in self.s.battery.update(reading) {
            let mut volts: heapless::String<16> = heapless::String::new();
            let parameters = match event {
                crate::battery::BatteryEvent::Warning(v) => {
                    let _ = core::fmt::write(&mut volts, format_args!("vBat={v:.2}"));
                    Some(volts.as_str())
                }
                _ => None,
            };
            self.send_status(Text::new(event.text(), parameters));
        }
    }

    fn announce(&mut self, now: Instant) {
        if self.s.server.is_none() {
            if now >= self.s.next_broadcast_at {
                let mac = self.io.radio.mac();
                self.send_report(&Report::Registration { mac });
                self.s.next_broadcast_at = now + REGISTRATION_PERIOD;
            }
            return;
        }
        if now >= self.s.next_heartbeat_at {
            self.send_heartbeat(now);
            self.s.next_heartbeat_at += HEARTBEAT_PERIOD;
            if self.s.next_heartbeat_at <= now {
                self.s.next_heartbeat_at = now + HEARTBEAT_PERIOD;
            }
        }
    }

    /// The radio's MAC address.
    pub fn mac(&self) -> MacAddress {
        self.io.radio.mac()
    }

    /// Everything counted since the first boot.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The server the robot registered with, if any.
    pub fn server(&self) -> Option<&HostConfig> {
        self.s.server.as_ref()
    }

    /// Whether a msgType 44 has registered the robot.
    pub fn is_registered(&self) -> bool {
        self.s.server.is_some()
    }

    /// How the robot is moving.
    pub fn drive(&self) -> Drive {
        self.s.drive
    }

    /// The wheel speeds last sent to the motors (stopped before the first poll).
    pub fn wheel_command(&self) -> WheelRps {
        self.s.wheels_sent.unwrap_or(WheelRps::STOP)
    }

    /// Current speed limits.
    pub fn limits(&self) -> Limits {
        self.s.limits
    }

    /// The onboard pose estimate (dead reckoning).
    pub fn pose_estimate(&self) -> Pose {
        self.s.odometry.pose()
    }

    /// The LED colour last set.
    pub fn led(&self) -> Rgb {
        self.s.led
    }

    /// Whether the robot is in deep sleep.
    pub fn is_asleep(&self) -> bool {
        self.s.asleep_until.is_some()
    }

    /// The board's peripherals.
    pub fn peripherals(&self) -> &Peripherals<B> {
        &self.io
    }

    /// The board's peripherals, mutable (the emulator sets its clock and plant here).
    pub fn peripherals_mut(&mut self) -> &mut Peripherals<B> {
        &mut self.io
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_fits_a_small_ram_budget() {
        // The ESP8266 has about 80 KiB of data RAM; the state machine's own state
        // (everything but the peripherals) stays well under 1 KiB.
        let bytes = core::mem::size_of::<State>() + core::mem::size_of::<Counters>();
        assert!(bytes < 1024, "{bytes} bytes");
    }
}
