//! Robot -> server messages: encoded by the firmware, parsed by servers.
//!
//! Units on the wire: `vBat`, `vBoost` in volts; `iBat`, `iMotorL`, `iMotorR` in
//! amperes (`iBat` positive while discharging, negative while charging); `rpsL`,
//! `rpsR` in wheel rev/s as the steppers run them; `tempL`, `tempR` in degrees
//! Celsius; `msgRecRate` in valid messages per second over the last heartbeat period;
//! `rssi` in dBm.

use serde::ser::{Serialize, SerializeStruct, Serializer};

use super::command::{ParseError, wire};
use super::fields::{FieldError, FieldProblem};
use super::json::{self, Object};
use super::msg_type::MsgType;
use super::{EncodeError, MAX_DATAGRAM_LEN};
use crate::hal::LinkInfo;
use crate::mac::MacAddress;

/// The once-per-second heartbeat (msgType 97).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Heartbeat {
    /// Battery voltage, V (`vBat`).
    pub v_bat_volts: f32,
    /// Battery current, A (`iBat`).
    pub i_bat_amps: f32,
    /// Left wheel speed, rev/s (`rpsL`).
    pub rps_l: f32,
    /// Right wheel speed, rev/s (`rpsR`).
    pub rps_r: f32,
    /// Left motor temperature, degrees C (`tempL`).
    pub temp_l_degc: f32,
    /// Right motor temperature, degrees C (`tempR`).
    pub temp_r_degc: f32,
    /// Left motor current, A (`iMotorL`).
    pub i_motor_l_amps: f32,
    /// Right motor current, A (`iMotorR`).
    pub i_motor_r_amps: f32,
    /// Valid messages received per second (`msgRecRate`).
    pub msg_rec_rate_hz: f32,
    /// Boost converter output, V (`vBoost`).
    pub v_boost_volts: f32,
    /// Whether the battery is charging (`charging`).
    pub charging: bool,
}

/// Capacity of a status or error text.
pub const TEXT_LEN: usize = 32;
/// Capacity of a status or error message's parameters.
pub const PARAMETERS_LEN: usize = 48;

/// A status (90) or error (91) message: `{msg, parameters?}`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Text {
    /// What happened, e.g. "battery warning".
    pub msg: heapless::String<TEXT_LEN>,
    /// Details, e.g. the field an error is about.
    pub parameters: Option<heapless::String<PARAMETERS_LEN>>,
}

impl Text {
    /// A text, cut to capacity at a character boundary if longer.
    pub fn new(msg: &str, parameters: Option<&str>) -> Self {
        Self {
            msg: truncated(msg),
            parameters: parameters.map(truncated),
        }
    }
}

fn truncated<const N: usize>(s: &str) -> heapless::String<N> {
    let mut out = heapless::String::new();
    for c in s.chars() {
        if out.push(c).is_err() {
            break;
        }
    }
    out
}

/// A message from a robot.
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    /// `{"MAC": ...}`, broadcast until the server answers with msgType 44.
    Registration {
        /// The robot's MAC address.
        mac: MacAddress,
    },
    /// 97.
    Heartbeat(Heartbeat),
    /// 22 reply.
    BattVolt {
        /// Battery voltage, V (`vBat`).
        v_bat_volts: f32,
        /// Battery current, A (`iBat`).
        i_bat_amps: f32,
    },
    /// 23 reply (`battEmpty`).
    BattEmpty {
        /// Below the empty threshold.
        batt_empty: bool,
    },
    /// 90.
    Status(Text),
    /// 91.
    Error(Text),
    /// 92: the radio link.
    Radio(LinkInfo),
}

fn text(o: &Object) -> Result<Text, FieldError> {
    Ok(Text {
        msg: o.string("msg")?,
        parameters: o.optional("parameters", Object::string)?,
    })
}

fn heartbeat(o: &Object) -> Result<Heartbeat, FieldError> {
    Ok(Heartbeat {
        v_bat_volts: o.f32("vBat")?,
        i_bat_amps: o.f32("iBat")?,
        rps_l: o.f32("rpsL")?,
        rps_r: o.f32("rpsR")?,
        temp_l_degc: o.f32("tempL")?,
        temp_r_degc: o.f32("tempR")?,
        i_motor_l_amps: o.f32("iMotorL")?,
        i_motor_r_amps: o.f32("iMotorR")?,
        msg_rec_rate_hz: o.f32("msgRecRate")?,
        v_boost_volts: o.f32("vBoost")?,
        charging: o.bool("charging")?,
    })
}

impl Report {
    /// Parses one datagram from a robot. Unknown fields are ignored.
    pub fn parse(bytes: &[u8]) -> Result<Report, ParseError> {
        if bytes.len() > MAX_DATAGRAM_LEN {
            return Err(ParseError::Oversized);
        }
        let o = json::parse_object(bytes).map_err(ParseError::Json)?;
        if o.get("msgType").is_none() {
            let mac: heapless::String<17> = o.string("MAC")?;
            let mac = mac
                .parse()
                .map_err(|_| FieldError::new("MAC", FieldProblem::Invalid))?;
            return Ok(Report::Registration { mac });
        }
        let code = o.int("msgType", 0, u16::MAX as i64)? as u16;
        let t = MsgType::from_code(code).ok_or(ParseError::UnknownMsgType(code))?;
        Ok(match t {
            MsgType::Heartbeat => Report::Heartbeat(heartbeat(&o)?),
            MsgType::GetBattVolt => Report::BattVolt {
                v_bat_volts: o.f32("vBat")?,
                i_bat_amps: o.f32("iBat")?,
            },
            MsgType::GetBattEmpty => Report::BattEmpty {
                batt_empty: o.bool("battEmpty")?,
            },
            MsgType::Status => Report::Status(text(&o)?),
            MsgType::Error => Report::Error(text(&o)?),
            MsgType::Radio => {
                let ssid = o.string("ssid")?;
                Report::Radio(LinkInfo {
                    channel: o.int("channel", 0, 255)? as u8,
                    phy_mode: o.int("phyMode", 0, 255)? as u8,
                    rssi_dbm: o.int("rssi", -128, 127)? as i8,
                    ssid,
                })
            }
            _ => return Err(ParseError::WrongDirection),
        })
    }

    /// Writes the report's JSON into `buf`; returns the length.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        serde_json_core::to_slice(self, buf).map_err(|_| EncodeError)
    }
}

fn serialize_text<S: Serializer>(s: S, t: MsgType, text: &Text) -> Result<S::Ok, S::Error> {
    let mut st = s.serialize_struct("msg", 3)?;
    st.serialize_field("msgType", &t.code())?;
    st.serialize_field("msg", text.msg.as_str())?;
    match &text.parameters {
        Some(p) => st.serialize_field("parameters", p.as_str())?,
        None => st.skip_field("parameters")?,
    }
    st.end()
}

impl Serialize for Report {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Report::Registration { mac } => {
                let mut st = s.serialize_struct("msg", 1)?;
                st.serialize_field("MAC", mac.to_text().as_str())?;
                st.end()
            }
            Report::Heartbeat(h) => wire!(s, MsgType::Heartbeat,
                "vBat" => &h.v_bat_volts,
                "iBat" => &h.i_bat_amps,
                "rpsL" => &h.rps_l,
                "rpsR" => &h.rps_r,
                "tempL" => &h.temp_l_degc,
                "tempR" => &h.temp_r_degc,
                "iMotorL" => &h.i_motor_l_amps,
                "iMotorR" => &h.i_motor_r_amps,
                "msgRecRate" => &h.msg_rec_rate_hz,
                "vBoost" => &h.v_boost_volts,
                "charging" => &h.charging,
            ),
            Report::BattVolt {
                v_bat_volts,
                i_bat_amps,
            } => wire!(s, MsgType::GetBattVolt, "vBat" => v_bat_volts, "iBat" => i_bat_amps),
            Report::BattEmpty { batt_empty } => {
                wire!(s, MsgType::GetBattEmpty, "battEmpty" => batt_empty)
            }
            Report::Status(text) => serialize_text(s, MsgType::Status, text),
            Report::Error(text) => serialize_text(s, MsgType::Error, text),
            Report::Radio(link) => wire!(s, MsgType::Radio,
                "channel" => &link.channel,
                "phyMode" => &link.phy_mode,
                "rssi" => &link.rssi_dbm,
                "ssid" => link.ssid.as_str(),
            ),
        }
    }
}
