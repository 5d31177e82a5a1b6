//! Conformance: motion and limit commands (1-7, 153), checked at the motors.

mod common;

use common::*;
use firmware::Drive;
use firmware::hal::Rgb;

fn assert_wheels(bot: &Bot, left: f32, right: f32) {
    let (l, r) = bot.wheels();
    assert!(
        (l - left).abs() < 1e-4 && (r - right).abs() < 1e-4,
        "wheels ({l}, {r}), want ({left}, {right})"
    );
}

#[test]
fn set_velocities_takes_m_per_s_and_rad_per_s() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":3,"v":0.05,"w":0}"#);
    // 0.05 / (2 pi 0.005) = 1.591549 rev/s on both wheels.
    assert_wheels(&bot, 1.591_549, 1.591_549);
    bot.server_sends(r#"{"msgType":3,"v":0,"w":1.5707964}"#);
    // pi/2 rad/s = 90 deg/s: (0.11 / 0.0314159) * (90 / 360) = 0.875352 rev/s.
    assert_wheels(&bot, -0.875_352, 0.875_352);
    assert_eq!(
        bot.robot.drive(),
        Drive::Velocity {
            v_mps: 0.0,
            w_radps: std::f32::consts::FRAC_PI_2
        }
    );
}

#[test]
fn set_velocities_max_takes_m_per_s_and_deg_per_s() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":4,"vMax":0.05,"wMax":45}"#);
    assert_eq!(bot.robot.limits().v_max_mps, 0.05);
    assert_eq!(bot.robot.limits().w_max_degps, 45.0);
    bot.server_sends(r#"{"msgType":3,"v":0.1,"w":0}"#);
    assert_wheels(&bot, 1.591_549, 1.591_549);
    bot.server_sends(r#"{"msgType":3,"v":0,"w":-3.0}"#);
    // Clamped to 45 deg/s: 3.501409 * 0.125 = 0.437676 rev/s.
    assert_wheels(&bot, 0.437_676, -0.437_676);
    // Above the hardware's ceiling: clamped to 0.254 m/s and 720 deg/s.
    bot.server_sends(r#"{"msgType":4,"vMax":5,"wMax":5000}"#);
    assert_eq!(bot.robot.limits().v_max_mps, 0.254);
    assert_eq!(bot.robot.limits().w_max_degps, 720.0);
}

#[test]
fn default_limits_are_the_conservative_ones() {
    let mut bot = Bot::registered();
    let l = bot.robot.limits();
    assert_eq!((l.v_max_mps, l.w_max_degps, l.rps_max), (0.1, 360.0, 4.0));
    bot.server_sends(r#"{"msgType":3,"v":1.0,"w":0}"#);
    // 0.1 m/s cap: 3.183099 rev/s, under rpsMax 4.
    assert_wheels(&bot, 3.183_099, 3.183_099);
}

#[test]
fn set_rps_is_scaled_jointly_under_rps_max() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":5,"rpsL":1.0,"rpsR":-2.0}"#);
    assert_wheels(&bot, 1.0, -2.0);
    bot.server_sends(r#"{"msgType":5,"rpsL":6.0,"rpsR":3.0}"#);
    assert_wheels(&bot, 4.0, 2.0);
    bot.server_sends(r#"{"msgType":6,"rpsMax":8}"#);
    assert_wheels(&bot, 6.0, 3.0);
    bot.server_sends(r#"{"msgType":6,"rpsMax":20}"#);
    assert_eq!(bot.robot.limits().rps_max, 8.0, "hardware ceiling");
    bot.server_sends(r#"{"msgType":6,"rpsMax":2}"#);
    assert_wheels(&bot, 2.0, 1.0);
}

#[test]
fn negative_limits_are_rejected_with_the_field_named() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":6,"rpsMax":-1}"#);
    assert_eq!(bot.robot.limits().rps_max, 4.0);
    let errors = bot.sent_of(91);
    assert_eq!(errors.len(), 1);
    assert_eq!(keys(&errors[0]), ["msg", "msgType", "parameters"]);
    assert_eq!(errors[0]["msg"], "bad field");
    assert_eq!(errors[0]["parameters"], "rpsMax: out of range");
    bot.advance_ms(300);
    bot.server_sends(r#"{"msgType":4,"vMax":0.1}"#);
    assert_eq!(bot.sent_of(91)[0]["parameters"], "wMax: missing field");
}

#[test]
fn set_led_rgb() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":7,"r":255,"g":128,"b":0}"#);
    let want = Rgb {
        r: 255,
        g: 128,
        b: 0,
    };
    assert_eq!(bot.robot.peripherals().leds.colour, want);
    assert_eq!(bot.robot.led(), want);
    bot.server_sends(r#"{"msgType":7,"r":256,"g":0,"b":0}"#);
    assert_eq!(bot.robot.led(), want, "out of range: unchanged");
    assert_eq!(bot.sent_of(91)[0]["parameters"], "r: out of range");
}

#[test]
fn stop_all_robots_stops_and_is_taken_from_anyone() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":3,"v":0.05,"w":0}"#);
    bot.deliver(STRANGER, br#"{"msgType":153}"#);
    bot.poll();
    assert_wheels(&bot, 0.0, 0.0);
    assert_eq!(bot.robot.drive(), Drive::Stopped);
    // Other commands from a stranger are ignored and counted.
    bot.deliver(STRANGER, br#"{"msgType":3,"v":0.05,"w":0}"#);
    bot.poll();
    assert_wheels(&bot, 0.0, 0.0);
    assert_eq!(bot.robot.counters().ignored, 1);
}

#[test]
fn commands_before_registration_are_ignored() {
    let mut bot = Bot::new();
    bot.poll();
    bot.server_sends(r#"{"msgType":3,"v":0.05,"w":0}"#);
    assert_wheels(&bot, 0.0, 0.0);
    assert_eq!(bot.robot.counters().ignored, 1);
}

#[test]
fn set_current_pose_sets_the_estimate() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":1,"x":0.5,"y":-0.25,"theta":1.0}"#);
    let p = bot.robot.pose_estimate();
    assert_eq!((p.x_m, p.y_m, p.theta_rad), (0.5, -0.25, 1.0));
    // Drive straight at 0.05 m/s for 0.4 s (inside the watchdog's 0.5 s): the
    // estimate moves 0.02 m along theta = 1.
    bot.server_sends(r#"{"msgType":3,"v":0.05,"w":0}"#);
    bot.run_ms(400, 10);
    let p = bot.robot.pose_estimate();
    assert!(close(p.x_m as f64, 0.5 + 0.02 * 1f64.cos(), 1e-4), "{p:?}");
    assert!(
        close(p.y_m as f64, -0.25 + 0.02 * 1f64.sin(), 1e-4),
        "{p:?}"
    );
}

#[test]
fn set_target_pose_drives_there_and_reports_arrival() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":1,"x":0,"y":0,"theta":0}"#);
    bot.server_sends(r#"{"msgType":2,"x":0.1,"y":0.05,"theta":1.57}"#);
    let mut arrived = false;
    // The server keeps talking (a battery query every 100 ms) so the watchdog holds.
    for _ in 0..200 {
        bot.run_ms(100, 10);
        bot.server_sends(r#"{"msgType":22}"#);
        if bot.sent_of(90).iter().any(|s| s["msg"] == "at target") {
            arrived = true;
            break;
        }
    }
    assert!(arrived, "never arrived: {:?}", bot.robot.pose_estimate());
    let p = bot.robot.pose_estimate();
    assert!(
        ((p.x_m - 0.1).powi(2) + (p.y_m - 0.05).powi(2)).sqrt() <= 0.01,
        "{p:?}"
    );
    assert!((p.theta_rad - 1.57).abs() <= 0.05, "{p:?}");
    assert_eq!(bot.robot.drive(), Drive::Stopped);
    assert_wheels(&bot, 0.0, 0.0);
}
