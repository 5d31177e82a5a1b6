//! Server -> robot messages: parsed by the firmware, encoded by servers.
//!
//! Units on the wire (the names are the protocol's): positions `x`, `y` in metres,
//! `theta` in radians; `v` and `vMax` in m/s; `w` in rad/s but `wMax` in deg/s (the
//! motor board's unit); `rpsL`, `rpsR`, `rpsMax` in wheel revolutions per second;
//! `sleepDuration` in seconds; LED channels 0..=255.

use core::net::Ipv4Addr;

use serde::ser::{Serialize, SerializeStruct, Serializer};

use super::fields::{FieldError, FieldProblem};
use super::json::{self, JsonError, Object};
use super::msg_type::MsgType;
use super::{EncodeError, MAX_DATAGRAM_LEN};
use crate::hal::{Network, Rgb};
use crate::pose::Pose;

/// The registration answer (msgType 44): where to send, where to listen, which network.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HostConfig {
    /// The server's address ("host").
    pub host: Ipv4Addr,
    /// The server's port the robot sends to ("send_to").
    pub send_to_port: u16,
    /// The network to join and the port to listen on ("ap", "pass", "cha", "receive_on").
    pub network: Network,
}

/// A message from the server.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// 44: registration answer.
    HostIp(HostConfig),
    /// 1: replace the onboard pose estimate.
    SetCurrentPose(Pose),
    /// 2: drive to this pose with the onboard controller.
    SetTargetPose(Pose),
    /// 3: drive at this body velocity.
    SetVelocities {
        /// Linear velocity, m/s (`v`).
        v_mps: f32,
        /// Angular velocity, rad/s (`w`).
        w_radps: f32,
    },
    /// 4: new velocity limits.
    SetVelocitiesMax {
        /// Largest |v|, m/s (`vMax`).
        v_max_mps: f32,
        /// Largest |omega|, deg/s (`wMax`).
        w_max_degps: f32,
    },
    /// 5: drive the wheels directly.
    SetRps {
        /// Left wheel, rev/s (`rpsL`).
        rps_l: f32,
        /// Right wheel, rev/s (`rpsR`).
        rps_r: f32,
    },
    /// 6: new wheel speed limit, rev/s (`rpsMax`).
    SetRpsMax {
        /// Largest wheel speed, rev/s.
        rps_max: f32,
    },
    /// 7: LED colour.
    SetLedRgb(Rgb),
    /// 22: ask for battery voltage and current.
    GetBattVolt,
    /// 23: ask whether the battery is empty.
    GetBattEmpty,
    /// 45: deep sleep for this many seconds (`sleepDuration`), then reboot.
    DeepSleep {
        /// Seconds, > 0.
        duration_secs: f32,
    },
    /// 153: stop now.
    StopAllRobots,
}

/// Why a datagram is not a command the robot can act on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParseError {
    /// Longer than [`MAX_DATAGRAM_LEN`].
    Oversized,
    /// Not a flat JSON object.
    Json(JsonError),
    /// A `msgType` nobody defined.
    UnknownMsgType(u16),
    /// A valid message meant for the other side: a robot's registration broadcast or
    /// report where a command was expected, or a command where a report was expected.
    WrongDirection,
    /// A known message with a bad field (including a missing or mistyped `msgType`).
    Field(FieldError),
}

impl From<FieldError> for ParseError {
    fn from(e: FieldError) -> Self {
        ParseError::Field(e)
    }
}

fn pose(o: &Object) -> Result<Pose, FieldError> {
    Ok(Pose {
        x_m: o.f32("x")?,
        y_m: o.f32("y")?,
        theta_rad: o.f32("theta")?,
    })
}

fn non_negative(o: &Object, key: &'static str) -> Result<f32, FieldError> {
    let v = o.f32(key)?;
    if v < 0.0 {
        return Err(FieldError::new(key, FieldProblem::OutOfRange));
    }
    Ok(v)
}

fn port(o: &Object, key: &'static str) -> Result<u16, FieldError> {
    Ok(o.int(key, 1, u16::MAX as i64)? as u16)
}

fn host_config(o: &Object) -> Result<HostConfig, FieldError> {
    let host_text: heapless::String<15> = o.string("host")?;
    let host = host_text
        .parse::<Ipv4Addr>()
        .map_err(|_| FieldError::new("host", FieldProblem::Invalid))?;
    Ok(HostConfig {
        host,
        send_to_port: port(o, "send_to")?,
        network: Network {
            ssid: o.optional("ap", Object::string)?.unwrap_or_default(),
            passphrase: o.optional("pass", Object::string)?.unwrap_or_default(),
            channel: o.optional("cha", |o, k| o.int(k, 1, 14))?.map(|c| c as u8),
            receive_on_port: port(o, "receive_on")?,
        },
    })
}

impl Command {
    /// The message's type.
    pub fn msg_type(&self) -> MsgType {
        match self {
            Command::HostIp(_) => MsgType::HostIp,
            Command::SetCurrentPose(_) => MsgType::SetCurrentPose,
            Command::SetTargetPose(_) => MsgType::SetTargetPose,
            Command::SetVelocities { .. } => MsgType::SetVelocities,
            Command::SetVelocitiesMax { .. } => MsgType::SetVelocitiesMax,
            Command::SetRps { .. } => MsgType::SetRps,
            Command::SetRpsMax { .. } => MsgType::SetRpsMax,
            Command::SetLedRgb(_) => MsgType::SetLedRgb,
            Command::GetBattVolt => MsgType::GetBattVolt,
            Command::GetBattEmpty => MsgType::GetBattEmpty,
            Command::DeepSleep { .. } => MsgType::DeepSleep,
            Command::StopAllRobots => MsgType::StopAllRobots,
        }
    }

    /// Parses one datagram. Unknown fields are ignored.
    pub fn parse(bytes: &[u8]) -> Result<Command, ParseError> {
        if bytes.len() > MAX_DATAGRAM_LEN {
            return Err(ParseError::Oversized);
        }
        let o = json::parse_object(bytes).map_err(ParseError::Json)?;
        if o.get("msgType").is_none() && o.get("MAC").is_some() {
            return Err(ParseError::WrongDirection);
        }
        let code = o.int("msgType", 0, u16::MAX as i64)? as u16;
        let t = MsgType::from_code(code).ok_or(ParseError::UnknownMsgType(code))?;
        Ok(match t {
            MsgType::HostIp => Command::HostIp(host_config(&o)?),
            MsgType::SetCurrentPose => Command::SetCurrentPose(pose(&o)?),
            MsgType::SetTargetPose => Command::SetTargetPose(pose(&o)?),
            MsgType::SetVelocities => Command::SetVelocities {
                v_mps: o.f32("v")?,
                w_radps: o.f32("w")?,
            },
            MsgType::SetVelocitiesMax => Command::SetVelocitiesMax {
                v_max_mps: non_negative(&o, "vMax")?,
                w_max_degps: non_negative(&o, "wMax")?,
            },
            MsgType::SetRps => Command::SetRps {
                rps_l: o.f32("rpsL")?,
                rps_r: o.f32("rpsR")?,
            },
            MsgType::SetRpsMax => Command::SetRpsMax {
                rps_max: non_negative(&o, "rpsMax")?,
            },
            MsgType::SetLedRgb => Command::SetLedRgb(Rgb {
                r: o.int("r", 0, 255)? as u8,
                g: o.int("g", 0, 255)? as u8,
                b: o.int("b", 0, 255)? as u8,
            }),
            MsgType::GetBattVolt => Command::GetBattVolt,
            MsgType::GetBattEmpty => Command::GetBattEmpty,
            MsgType::DeepSleep => {
                let secs = o.f32("sleepDuration")?;
                if secs <= 0.0 {
                    return Err(FieldError::new("sleepDuration", FieldProblem::OutOfRange).into());
                }
                Command::DeepSleep {
                    duration_secs: secs,
                }
            }
            MsgType::StopAllRobots => Command::StopAllRobots,
            MsgType::Status | MsgType::Error | MsgType::Radio | MsgType::Heartbeat => {
                return Err(ParseError::WrongDirection);
            }
        })
    }

    /// Writes the command's JSON into `buf`; returns the length.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        serde_json_core::to_slice(self, buf).map_err(|_| EncodeError)
    }
}

/// Serializes a message: `msgType` first, then the named fields.
macro_rules! wire {
    ($s:expr, $t:expr $(, $k:literal => $v:expr)* $(,)?) => {{
        let mut st = $s.serialize_struct("msg", 1 $(+ wire!(@one $k))*)?;
        st.serialize_field("msgType", &$t.code())?;
        $( st.serialize_field($k, $v)?; )*
        st.end()
    }};
    (@one $k:literal) => { 1 };
}
pub(crate) use wire;

impl Serialize for Command {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let t = self.msg_type();
        match self {
            Command::HostIp(h) => {
                let mut host: heapless::String<15> = heapless::String::new();
                // An IPv4 address is at most 15 characters: cannot fail.
                let _ = core::fmt::write(&mut host, format_args!("{}", h.host));
                let n = &h.network;
                let mut st = s.serialize_struct("msg", 7)?;
                st.serialize_field("msgType", &t.code())?;
                st.serialize_field("send_to", &h.send_to_port)?;
                st.serialize_field("receive_on", &n.receive_on_port)?;
                st.serialize_field("host", host.as_str())?;
                st.serialize_field("ap", n.ssid.as_str())?;
                st.serialize_field("pass", n.passphrase.as_str())?;
                match n.channel {
                    Some(c) => st.serialize_field("cha", &c)?,
                    None => st.skip_field("cha")?,
                }
                st.end()
            }
            Command::SetCurrentPose(p) | Command::SetTargetPose(p) => {
                wire!(s, t, "x" => &p.x_m, "y" => &p.y_m, "theta" => &p.theta_rad)
            }
            Command::SetVelocities { v_mps, w_radps } => wire!(s, t, "v" => v_mps, "w" => w_radps),
            Command::SetVelocitiesMax {
                v_max_mps,
                w_max_degps,
            } => wire!(s, t, "vMax" => v_max_mps, "wMax" => w_max_degps),
            Command::SetRps { rps_l, rps_r } => wire!(s, t, "rpsL" => rps_l, "rpsR" => rps_r),
            Command::SetRpsMax { rps_max } => wire!(s, t, "rpsMax" => rps_max),
            Command::SetLedRgb(c) => wire!(s, t, "r" => &c.r, "g" => &c.g, "b" => &c.b),
            Command::DeepSleep { duration_secs } => wire!(s, t, "sleepDuration" => duration_secs),
            Command::GetBattVolt | Command::GetBattEmpty | Command::StopAllRobots => wire!(s, t),
        }
    }
}
