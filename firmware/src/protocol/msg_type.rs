//! The numeric `msgType` of every GRITSBot message.

/// Message type numbers, as the ESP8266 firmware defines them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum MsgType {
    /// Server -> robot: set the onboard pose estimate `{x, y, theta}`.
    SetCurrentPose = 1,
    /// Server -> robot: drive to a pose `{x, y, theta}`.
    SetTargetPose = 2,
    /// Server -> robot: `{v (m/s), w (rad/s)}`.
    SetVelocities = 3,
    /// Server -> robot: `{vMax (m/s), wMax (deg/s)}`.
    SetVelocitiesMax = 4,
    /// Server -> robot: wheel speeds `{rpsL, rpsR}` in rev/s.
    SetRps = 5,
    /// Server -> robot: `{rpsMax}` in rev/s.
    SetRpsMax = 6,
    /// Server -> robot: LED colour `{r, g, b}`, 0..=255.
    SetLedRgb = 7,
    /// Both ways: request, and the reply `{vBat (V), iBat (A)}`.
    GetBattVolt = 22,
    /// Both ways: request, and the reply `{battEmpty}`.
    GetBattEmpty = 23,
    /// Server -> robot: registration answer (MSG_HOST_IP).
    HostIp = 44,
    /// Server -> robot: `{sleepDuration (s)}`.
    DeepSleep = 45,
    /// Robot -> server: `{msg, parameters?}`.
    Status = 90,
    /// Robot -> server: `{msg, parameters?}`.
    Error = 91,
    /// Robot -> server: `{channel, phyMode, rssi, ssid}`.
    Radio = 92,
    /// Robot -> server: the once-per-second heartbeat.
    Heartbeat = 97,
    /// Server -> robot(s): stop now.
    StopAllRobots = 153,
}

impl MsgType {
    /// All types, in numeric order.
    pub const ALL: [MsgType; 16] = [
        MsgType::SetCurrentPose,
        MsgType::SetTargetPose,
        MsgType::SetVelocities,
        MsgType::SetVelocitiesMax,
        MsgType::SetRps,
        MsgType::SetRpsMax,
        MsgType::SetLedRgb,
        MsgType::GetBattVolt,
        MsgType::GetBattEmpty,
        MsgType::HostIp,
        MsgType::DeepSleep,
        MsgType::Status,
        MsgType::Error,
        MsgType::Radio,
        MsgType::Heartbeat,
        MsgType::StopAllRobots,
    ];

    /// The wire number.
    pub const fn code(self) -> u16 {
        self as u16
    }

    /// The type with wire number `code`, if there is one.
    pub fn from_code(code: u16) -> Option<MsgType> {
        Self::ALL.into_iter().find(|t| t.code() == code)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip() {
        for t in MsgType::ALL {
            assert_eq!(MsgType::from_code(t.code()), Some(t));
        }
        assert_eq!(MsgType::from_code(0), None);
        assert_eq!(MsgType::from_code(98), None);
        assert_eq!(MsgType::HostIp.code(), 44);
        assert_eq!(MsgType::StopAllRobots.code(), 153);
    }
}
