//! The motor board's maths: (v, omega) to wheel revolutions per second, speed limits,
//! and the steppers' step-rate quantization.
//!
//! With wheel circumference `c_wheel = 2 pi 0.005 m` and track circumference
//! `c_track = 0.11 m` (the circle the wheels run on when turning in place, so the
//! wheel base is `c_track / pi`), the motor board maps a body velocity to wheel speeds:
//!
//! ```text
//! rps_left  = v / c_wheel - (c_track / c_wheel) (omega_degps / 360)
//! rps_right = v / c_wheel + (c_track / c_wheel) (omega_degps / 360)
//! ```
//!
//! and when either wheel would exceed `rps_max`, both are scaled by the same factor, so
//! the path's curvature is kept and only the speed along it drops.
//!
//! On the real GRITSBot this runs on the motor board (ATmega 168); here it lives in the
//! same crate, and [`Motors`](crate::hal::Motors) takes the resulting wheel speeds.

/// Wheel radius in metres.
pub const WHEEL_RADIUS_M: f32 = 0.005;
/// Wheel circumference in metres (about 0.0314 m).
pub const WHEEL_CIRCUMFERENCE_M: f32 = 2.0 * core::f32::consts::PI * WHEEL_RADIUS_M;
/// Track circumference in metres: one robot revolution moves each wheel this far.
pub const TRACK_CIRCUMFERENCE_M: f32 = 0.11;
/// Distance between the wheels in metres (`c_track / pi`, about 0.035 m).
pub const WHEEL_BASE_M: f32 = TRACK_CIRCUMFERENCE_M / core::f32::consts::PI;
/// Stepper steps per wheel revolution.
pub const STEPS_PER_REV: u32 = 60;
/// Fastest wheel speed the steppers reach, in revolutions per second.
pub const RPS_HARDWARE_MAX: f32 = 8.0;
/// Fastest linear speed the reference quotes, in m/s (8 rps x c_wheel is 0.2513 m/s:
/// the quoted 0.254 m/s is kept as the ceiling for `vMax`).
pub const V_HARDWARE_MAX_MPS: f32 = 0.254;
/// Fastest turn rate, in degrees per second.
pub const W_HARDWARE_MAX_DEGPS: f32 = 720.0;

/// Wheel speeds in revolutions per second; positive drives the robot forward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelRps {
    /// Left wheel, rev/s.
    pub left: f32,
    /// Right wheel, rev/s.
    pub right: f32,
}

impl WheelRps {
    /// Both wheels stopped.
    pub const STOP: WheelRps = WheelRps {
        left: 0.0,
        right: 0.0,
    };

    /// Whether either wheel turns.
    pub fn is_moving(&self) -> bool {
        self.left != 0.0 || self.right != 0.0
    }
}

/// The speed limits the server may change (msgTypes 4 and 6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest |v| in m/s (`vMax`).
    pub v_max_mps: f32,
    /// Largest |omega| in degrees per second (`wMax`).
    pub w_max_degps: f32,
    /// Largest wheel speed in rev/s (`rpsMax`).
    pub rps_max: f32,
}

impl Default for Limits {
    /// The firmware's conservative defaults: 0.1 m/s, 360 deg/s, 4 rps.
    fn default() -> Self {
        Self {
            v_max_mps: 0.1,
            w_max_degps: 360.0,
            rps_max: 4.0,
        }
    }
}

/// The plain mapping from a body velocity to wheel speeds, without limits.
pub fn wheel_rps(v_mps: f32, w_degps: f32) -> WheelRps {
    let forward = v_mps / WHEEL_CIRCUMFERENCE_M;
    let turn = (TRACK_CIRCUMFERENCE_M / WHEEL_CIRCUMFERENCE_M) * (w_degps / 360.0);
    WheelRps {
        left: forward - turn,
        right: forward + turn,
    }
}

/// The inverse mapping: body velocity (m/s, rad/s) from wheel speeds.
pub fn body_velocity(rps: WheelRps) -> (f32, f32) {
    let v_left_mps = rps.left * WHEEL_CIRCUMFERENCE_M;
    let v_right_mps = rps.right * WHEEL_CIRCUMFERENCE_M;
    let v_mps = 0.5 * (v_left_mps + v_right_mps);
    let w_radps = (v_right_mps - v_left_mps) / WHEEL_BASE_M;
    (v_mps, w_radps)
}

/// Scales both wheels by one factor so that neither exceeds `rps_max` (keeps the ratio).
pub fn scale_jointly(rps: WheelRps, rps_max: f32) -> WheelRps {
    let fastest = rps.left.abs().max(rps.right.abs());
    if fastest <= rps_max || fastest == 0.0 {
        return rps;
    }
    let k = rps_max.max(0.0) / fastest;
    WheelRps {
        left: rps.left * k,
        right: rps.right * k,
    }
}

/// The whole velocity path: clamp v to `vMax`, omega to `wMax` (converted from rad/s
/// to deg/s, as the motor board wants it), map to wheels and scale under `rpsMax`.
pub fn drive(v_mps: f32, w_radps: f32, limits: &Limits) -> WheelRps {
    let v = clamp_sym(v_mps, limits.v_max_mps);
    let w_degps = clamp_sym(w_radps.to_degrees(), limits.w_max_degps);
    scale_jointly(wheel_rps(v, w_degps), limits.rps_max)
}

/// Clamps to `[-limit, limit]`; NaN becomes zero (stopping is the safe reading).
fn clamp_sym(x: f32, limit: f32) -> f32 {
    if x.is_nan() {
        return 0.0;
    }
    x.clamp(-limit.abs(), limit.abs())
}

/// The motor board's step timer: steps are timed in whole ticks of a 250 kHz timer
/// (16 MHz / 64) with a 16-bit compare register, so only some speeds exist.
pub mod stepper {
    use super::STEPS_PER_REV;

    /// Step timer frequency in Hz.
    pub const TIMER_HZ: f32 = 250_000.0;
    /// Longest step period the 16-bit timer can count, in ticks.
    pub const MAX_PERIOD_TICKS: u32 = u16::MAX as u32;

    /// Slowest wheel speed that still steps, in rev/s (about 0.064 rps): slower commands
    /// stop the wheel.
    pub fn min_rps() -> f32 {
        TIMER_HZ / (MAX_PERIOD_TICKS as f32 * STEPS_PER_REV as f32)
    }

    /// The step period in timer ticks for a wheel speed, or `None` if the wheel
    /// stands still (zero, NaN or slower than [`min_rps`]).
    pub fn period_ticks(rps: f32) -> Option<u32> {
        let steps_per_sec = rps.abs() * STEPS_PER_REV as f32;
        if steps_per_sec.is_nan() || steps_per_sec <= 0.0 {
            return None;
        }
        let ticks = TIMER_HZ / steps_per_sec + 0.5;
        if ticks > MAX_PERIOD_TICKS as f32 + 0.5 {
            return None;
        }
        Some((ticks as u32).max(1))
    }

    /// The speed the stepper really runs for a commanded speed, in rev/s (same sign).
    pub fn quantize(rps: f32) -> f32 {
        match period_ticks(rps) {
            None => 0.0,
            Some(ticks) => {
                let q = TIMER_HZ / (ticks as f32 * STEPS_PER_REV as f32);
                if rps < 0.0 { -q } else { q }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn constants_match_the_reference() {
        assert!(close(WHEEL_CIRCUMFERENCE_M, 0.0314, 1e-4));
        assert!(close(WHEEL_BASE_M, 0.035014, 1e-5));
    }

    #[test]
    fn body_velocity_inverts_the_mapping() {
        for (v, w_degps) in [(0.05, 0.0), (0.0, 90.0), (-0.08, 200.0), (0.1, -360.0)] {
            let (v2, w2_radps) = body_velocity(wheel_rps(v, w_degps));
            assert!(close(v2, v, 1e-6), "v {v} -> {v2}");
            assert!(
                close(w2_radps.to_degrees(), w_degps, 1e-3),
                "w {w_degps} -> {w2_radps}"
            );
        }
    }

    #[test]
    fn nan_commands_stop() {
        assert_eq!(
            drive(f32::NAN, f32::NAN, &Limits::default()),
            WheelRps::STOP
        );
    }

    #[test]
    fn quantization_is_coarse_only_when_slow() {
        // 4 rps = 240 steps/s = 1041.67 ticks -> 1042 ticks -> 3.99872 rps.
        assert_eq!(stepper::period_ticks(4.0), Some(1042));
        assert!(close(stepper::quantize(4.0), 3.998_720_4, 1e-5));
        assert!(close(stepper::quantize(-4.0), -3.998_720_4, 1e-5));
        assert_eq!(stepper::quantize(0.0), 0.0);
        assert_eq!(
            stepper::quantize(0.05),
            0.0,
            "below the 16-bit timer's slowest step"
        );
        assert!(stepper::quantize(0.07) > 0.0);
        assert_eq!(stepper::quantize(f32::NAN), 0.0);
    }
}
