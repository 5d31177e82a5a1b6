//! Where the current goes: the robot's electrical load, in amperes.
//!
//! Tuned so that driving with both wheels at the default `rpsMax` of 4 rps draws
//! 0.6 A, which empties the 400 mAh cell in 40 minutes (the paper's "up to 40 min per
//! charge"). Stepper drivers are switched off when a wheel stands still.

use crate::motor::WheelRps;

/// ESP8266 with WiFi on, LEDs and regulators, in amperes.
pub const AWAKE_BASE_AMPS: f32 = 0.12;
/// ESP8266 in deep sleep, in amperes (about 20 microamperes).
pub const ASLEEP_BASE_AMPS: f32 = 20e-6;
/// A stepper's holding current once its driver is enabled, in amperes.
pub const MOTOR_ENABLED_AMPS: f32 = 0.2;
/// Extra stepper current per rev/s of wheel speed, in amperes.
pub const MOTOR_AMPS_PER_RPS: f32 = 0.01;

/// One motor's current at a wheel speed, in amperes (zero when it stands still).
pub fn motor_amps(rps: f32) -> f32 {
    if rps == 0.0 || rps.is_nan() {
        0.0
    } else {
        MOTOR_ENABLED_AMPS + MOTOR_AMPS_PER_RPS * rps.abs()
    }
}

/// The whole robot's current draw, in amperes.
pub fn robot_load_amps(wheels: WheelRps, asleep: bool) -> f32 {
    if asleep {
        return ASLEEP_BASE_AMPS;
    }
    AWAKE_BASE_AMPS + motor_amps(wheels.left) + motor_amps(wheels.right)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_driving_draws_600_ma() {
        let amps = robot_load_amps(
            WheelRps {
                left: 4.0,
                right: -4.0,
            },
            false,
        );
        assert!((amps - 0.6).abs() < 1e-6, "{amps}");
        assert_eq!(robot_load_amps(WheelRps::STOP, false), AWAKE_BASE_AMPS);
        assert_eq!(
            robot_load_amps(
                WheelRps {
                    left: 4.0,
                    right: 4.0
                },
                true
            ),
            ASLEEP_BASE_AMPS
        );
    }
}
