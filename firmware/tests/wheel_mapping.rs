//! The motor board's (v, omega) -> wheel rev/s mapping against values computed by
//! hand from the reference: c_wheel = 2 pi 0.005 = 0.0314159 m, c_track = 0.11 m,
//! c_track / c_wheel = 3.501409.

use firmware::motor::{self, Limits, WheelRps, stepper};

fn check(got: WheelRps, left: f32, right: f32) {
    assert!(
        (got.left - left).abs() < 1e-4 && (got.right - right).abs() < 1e-4,
        "got ({}, {}), want ({left}, {right})",
        got.left,
        got.right
    );
}

#[test]
fn straight_line() {
    // 0.1 / 0.0314159 = 3.183099
    check(motor::wheel_rps(0.1, 0.0), 3.183_099, 3.183_099);
    check(motor::wheel_rps(-0.05, 0.0), -1.591_549, -1.591_549);
}

#[test]
fn turn_in_place() {
    // 3.501409 * 90 / 360 = 0.875352, left backwards for a counter-clockwise turn.
    check(motor::wheel_rps(0.0, 90.0), -0.875_352, 0.875_352);
    // 360 deg/s: 3.501409 rev/s per wheel.
    check(motor::wheel_rps(0.0, -360.0), 3.501_409, -3.501_409);
}

#[test]
fn arc_scaled_jointly_under_rps_max() {
    // v = 0.1, w = 180 deg/s: 3.183099 -/+ 1.750704 = (1.432395, 4.933803);
    // the right wheel exceeds 4, so both scale by 4 / 4.933803 = 0.810733.
    let raw = motor::wheel_rps(0.1, 180.0);
    check(raw, 1.432_395, 4.933_803);
    let scaled = motor::scale_jointly(raw, 4.0);
    check(scaled, 1.161_283, 4.0);
    assert!(
        (scaled.left / scaled.right - raw.left / raw.right).abs() < 1e-6,
        "curvature kept"
    );
    // Through the whole path with limits wide enough not to clamp v or w.
    let limits = Limits {
        v_max_mps: 0.2,
        w_max_degps: 720.0,
        rps_max: 4.0,
    };
    check(
        motor::drive(0.1, 180f32.to_radians(), &limits),
        1.161_283,
        4.0,
    );
}

#[test]
fn full_speed_figures() {
    // 8 rps is 8 * 0.0314159 = 0.251327 m/s (the reference rounds to 0.254).
    let (v, _) = motor::body_velocity(WheelRps {
        left: 8.0,
        right: 8.0,
    });
    assert!((v - 0.251_327).abs() < 1e-5);
    // 720 deg/s needs 7.002818 rev/s per wheel: within the 8 rps hardware limit.
    check(motor::wheel_rps(0.0, 720.0), -7.002_818, 7.002_818);
}

#[test]
fn limits_clamp_before_mapping() {
    let limits = Limits::default();
    // v clamped to 0.1 m/s, w to 360 deg/s: (3.183099 -/+ 3.501409) = (-0.318310, 6.684508),
    // then scaled by 4 / 6.684508 = 0.598399: (-0.190476, 4.0).
    check(motor::drive(0.5, 10.0, &limits), -0.190_476, 4.0);
}

#[test]
fn stepper_quantization_by_hand() {
    // 250 kHz timer, 60 steps/rev. 1 rps = 60 steps/s = 4166.67 ticks -> 4167 ticks
    // -> 250000 / (4167 * 60) = 0.999920 rps.
    assert_eq!(stepper::period_ticks(1.0), Some(4167));
    assert!((stepper::quantize(1.0) - 0.999_920).abs() < 1e-6);
    // 8 rps = 480 steps/s = 520.83 ticks -> 521 -> 7.997441 rps.
    assert!((stepper::quantize(8.0) - 7.997_441).abs() < 1e-5);
    // The slowest step the 16-bit timer can time: 250000 / (65535 * 60) = 0.063579 rps.
    assert!((stepper::min_rps() - 0.063_579).abs() < 1e-6);
}
