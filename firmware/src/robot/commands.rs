//! What the robot does with each message, and what it sends back.

use core::net::SocketAddrV4;

use super::state::{Drive, MAX_SLEEP, Robot};
use crate::counters::bump;
use crate::hal::{Battery, Board, ChargerStatus, Destination, Leds, Motors, Radio, Rgb};
use crate::motor::{RPS_HARDWARE_MAX, V_HARDWARE_MAX_MPS, W_HARDWARE_MAX_DEGPS, WheelRps};
use crate::protocol::json::JsonError;
use crate::protocol::{Command, Heartbeat, HostConfig, MAX_TX_LEN, ParseError, Report, Text};
use crate::time::{Duration, Instant};

use super::state::{DEFAULT_SERVER_PORT, ERROR_REPLY_INTERVAL};

impl<B: Board> Robot<B> {
    /// Acts on a valid command. Registration and stop are taken from anyone; every
    /// other command only from the registered server's host.
    pub(super) fn accept(&mut self, now: Instant, from: SocketAddrV4, command: Command) {
        let from_server = self.s.server.as_ref().is_some_and(|h| *from.ip() == h.host);
        match command {
            Command::HostIp(config) => self.register(now, config),
            Command::StopAllRobots => self.s.drive = Drive::Stopped,
            _ if !from_server => {
                bump(&mut self.counters.ignored);
                return;
            }
            Command::SetCurrentPose(p) => self.s.odometry.set(p),
            Command::SetTargetPose(p) => self.s.drive = Drive::ToPose(p),
            Command::SetVelocities { v_mps, w_radps } => {
                self.s.drive = Drive::Velocity { v_mps, w_radps }
            }
            Command::SetVelocitiesMax {
                v_max_mps,
                w_max_degps,
            } => {
                self.s.limits.v_max_mps = v_max_mps.min(V_HARDWARE_MAX_MPS);
                self.s.limits.w_max_degps = w_max_degps.min(W_HARDWARE_MAX_DEGPS);
            }
            Command::SetRps { rps_l, rps_r } => {
                self.s.drive = Drive::Wheels(WheelRps {
                    left: rps_l,
                    right: rps_r,
                })
            }
            Command::SetRpsMax { rps_max } => self.s.limits.rps_max = rps_max.min(RPS_HARDWARE_MAX),
            Command::SetLedRgb(colour) => self.set_led(colour),
            Command::GetBattVolt => {
                let r = self.io.battery.read();
                self.send_report(&Report::BattVolt {
                    v_bat_volts: r.v_bat_volts,
                    i_bat_amps: r.i_bat_amps,
                });
            }
            Command::GetBattEmpty => {
                let r = self.io.battery.read();
                self.send_report(&Report::BattEmpty {
                    batt_empty: r.v_bat_volts < crate::battery::BATT_EMPTY_VOLTS,
                });
            }
            Command::DeepSleep { duration_secs } => self.sleep(now, duration_secs),
        }
        bump(&mut self.counters.accepted);
        self.s.last_command_at = Some(now);
        self.s.window_messages = self.s.window_messages.saturating_add(1);
    }

    fn register(&mut self, now: Instant, config: HostConfig) {
        if self.io.radio.join(&config.network).is_err() {
            bump(&mut self.counters.send_failures);
        }
        self.s.server = Some(config);
        self.s.battery.report_again();
        bump(&mut self.counters.registrations);
        self.s.next_heartbeat_at = now;
        self.s.window_start_at = now;
        self.s.window_messages = 0;
        let link = self.io.radio.link();
        self.send_report(&Report::Radio(link));
    }

    fn set_led(&mut self, colour: Rgb) {
        self.io.leds.set_rgb(colour);
        self.s.led = colour;
    }

    fn sleep(&mut self, now: Instant, duration_secs: f32) {
        let duration = Duration::from_secs_f32(duration_secs).min(MAX_SLEEP);
        let mut secs: heapless::String<24> = heapless::String::new();
        let _ = core::fmt::write(
            &mut secs,
            format_args!("sleepDuration={:.3}", duration.as_secs_f32()),
        );
        self.send_status(Text::new("sleeping", Some(secs.as_str())));
        self.s.drive = Drive::Stopped;
        self.set_wheels(WheelRps::STOP);
        self.set_led(Rgb::default());
        self.s.asleep_until = Some(now + duration);
    }

    /// Counts a datagram that is not a usable command and, if it came from the
    /// server, tells the server why (rate-limited).
    pub(super) fn reject(&mut self, now: Instant, from: SocketAddrV4, e: ParseError, len: usize) {
        let c = &mut self.counters;
        let mut detail: heapless::String<48> = heapless::String::new();
        let msg = match e {
            ParseError::Oversized => {
                bump(&mut c.oversized);
                let _ = core::fmt::write(&mut detail, format_args!("len={len}"));
                "oversized message"
            }
            ParseError::Json(JsonError::Truncated) => {
                bump(&mut c.truncated);
                "truncated message"
            }
            ParseError::Json(_) => {
                bump(&mut c.malformed);
                "malformed message"
            }
            ParseError::UnknownMsgType(code) => {
                bump(&mut c.unknown_type);
                let _ = core::fmt::write(&mut detail, format_args!("msgType={code}"));
                "unknown msgType"
            }
            ParseError::Field(f) => {
                bump(&mut c.bad_field);
                let _ = core::fmt::write(
                    &mut detail,
                    format_args!("{}: {}", f.field, f.problem.text()),
                );
                "bad field"
            }
            ParseError::WrongDirection => {
                bump(&mut c.ignored);
                return;
            }
        };
        let from_server = self.s.server.as_ref().is_some_and(|h| *from.ip() == h.host);
        if !from_server {
            return;
        }
        if now < self.s.next_error_at {
            bump(&mut self.counters.errors_suppressed);
            return;
        }
        self.s.next_error_at = now + ERROR_REPLY_INTERVAL;
        let parameters = (!detail.is_empty()).then_some(detail.as_str());
        self.send_report(&Report::Error(Text::new(msg, parameters)));
    }

    pub(super) fn send_heartbeat(&mut self, now: Instant) {
        let window = now - self.s.window_start_at;
        let rate_hz = if window > Duration::ZERO {
            self.s.window_messages as f32 / window.as_secs_f32()
        } else {
            0.0
        };
        self.s.window_start_at = now;
        self.s.window_messages = 0;
        let t = self.io.motors.telemetry();
        let b = *self.s.battery.last();
        let heartbeat = Heartbeat {
            v_bat_volts: b.v_bat_volts,
            i_bat_amps: b.i_bat_amps,
            rps_l: t.rps.left,
            rps_r: t.rps.right,
            temp_l_degc: t.temp_l_degc,
            temp_r_degc: t.temp_r_degc,
            i_motor_l_amps: t.current_l_amps,
            i_motor_r_amps: t.current_r_amps,
            msg_rec_rate_hz: rate_hz,
            v_boost_volts: b.v_boost_volts,
            charging: b.charger == ChargerStatus::Charging,
        };
        self.send_report(&Report::Heartbeat(heartbeat));
    }

    /// Sends a status message (msgType 90) if registered.
    pub(super) fn send_status(&mut self, text: Text) {
        self.send_report(&Report::Status(text));
    }

    /// Encodes and sends a report: registration to the broadcast address, everything
    /// else to the server (dropped while unregistered).
    pub(super) fn send_report(&mut self, report: &Report) {
        let to = match (report, &self.s.server) {
            (Report::Registration { .. }, _) => Destination::Broadcast {
                port: DEFAULT_SERVER_PORT,
            },
            (_, Some(h)) => Destination::Unicast(SocketAddrV4::new(h.host, h.send_to_port)),
            (_, None) => return,
        };
        let mut buf = [0u8; MAX_TX_LEN];
        let sent = match report.encode(&mut buf) {
            Ok(len) => self.io.radio.send(to, &buf[..len]).is_ok(),
            Err(_) => false,
        };
        if !sent {
            bump(&mut self.counters.send_failures);
        }
    }
}
