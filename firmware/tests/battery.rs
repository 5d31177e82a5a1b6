//! Battery: queries 22 and 23, status messages, deep sleep, and the cell model's
//! run time and charge time.

mod common;

use common::*;
use firmware::battery::{LipoModel, load};
use firmware::hal::ChargerStatus;
use firmware::motor::WheelRps;
use firmware::time::Duration;

#[test]
fn get_batt_volt_replies_volts_and_amps() {
    let mut bot = Bot::registered();
    bot.robot.peripherals_mut().battery.reading.v_bat_volts = 3.87;
    bot.robot.peripherals_mut().battery.reading.i_bat_amps = 0.45;
    bot.server_sends(r#"{"msgType":22}"#);
    let replies = bot.sent_of(22);
    assert_eq!(replies.len(), 1);
    assert_eq!(keys(&replies[0]), ["iBat", "msgType", "vBat"]);
    assert!(close(replies[0]["vBat"].as_f64().unwrap(), 3.87, 1e-6));
    assert!(close(replies[0]["iBat"].as_f64().unwrap(), 0.45, 1e-6));
}

#[test]
fn get_batt_empty_replies_a_boolean() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":23}"#);
    let r = bot.sent_of(23);
    assert_eq!(keys(&r[0]), ["battEmpty", "msgType"]);
    assert_eq!(r[0]["battEmpty"], false);
    bot.robot.peripherals_mut().battery.reading.v_bat_volts = 3.35;
    bot.server_sends(r#"{"msgType":23}"#);
    assert_eq!(bot.sent_of(23)[0]["battEmpty"], true);
}

#[test]
fn battery_warning_below_3_5_volts() {
    let mut bot = Bot::registered();
    bot.robot.peripherals_mut().battery.reading.v_bat_volts = 3.51;
    bot.run_ms(10, 10);
    assert!(bot.sent_of(90).is_empty());
    bot.robot.peripherals_mut().battery.reading.v_bat_volts = 3.49;
    bot.run_ms(10, 10);
    let s = bot.sent_of(90);
    assert_eq!(s.len(), 1);
    assert_eq!(keys(&s[0]), ["msg", "msgType", "parameters"]);
    assert_eq!(s[0]["msg"], "battery warning");
    assert_eq!(s[0]["parameters"], "vBat=3.49");
    bot.run_ms(1000, 10);
    assert!(bot.sent_of(90).is_empty(), "once, not every poll");
}

#[test]
fn charger_states_become_status_messages() {
    let mut bot = Bot::registered();
    for (state, text) in [
        (ChargerStatus::Charging, "charging"),
        (ChargerStatus::Charged, "charged"),
        (ChargerStatus::Fault, "charging failed"),
    ] {
        bot.robot.peripherals_mut().battery.reading.charger = state;
        bot.run_ms(10, 10);
        let s = bot.sent_of(90);
        assert_eq!(s.len(), 1, "{text}");
        assert_eq!(s[0]["msg"], text);
        assert_eq!(keys(&s[0]), ["msg", "msgType"], "no parameters");
    }
}

#[test]
fn battery_state_before_registration_is_reported_on_registration() {
    let mut bot = Bot::new();
    bot.robot.peripherals_mut().battery.reading.charger = ChargerStatus::Charging;
    bot.robot.peripherals_mut().battery.reading.v_bat_volts = 3.45;
    bot.run_ms(100, 10);
    bot.server_sends(&host_ip());
    bot.poll();
    let texts: Vec<_> = bot
        .sent_of(90)
        .iter()
        .map(|s| s["msg"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(texts, ["charging", "battery warning"]);
    // Re-registering repeats the report (the server may have restarted).
    bot.server_sends(&host_ip());
    bot.poll();
    assert_eq!(bot.sent_of(90).len(), 2);
}

#[test]
fn deep_sleep_stops_everything_then_reboots() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":7,"r":10,"g":20,"b":30}"#);
    bot.server_sends(r#"{"msgType":3,"v":0.05,"w":0}"#);
    bot.server_sends(r#"{"msgType":45,"sleepDuration":2.5}"#);
    let s = bot.sent_of(90);
    assert_eq!(s[0]["msg"], "sleeping");
    assert_eq!(s[0]["parameters"], "sleepDuration=2.500");
    assert!(bot.robot.is_asleep());
    assert_eq!(bot.wheels(), (0.0, 0.0));
    assert_eq!(bot.robot.led(), Default::default());

    // Asleep: hears nothing, sends nothing.
    bot.run_ms(1000, 10);
    bot.server_sends(r#"{"msgType":3,"v":0.05,"w":0}"#);
    bot.run_ms(1400, 10);
    assert_eq!(bot.wheels(), (0.0, 0.0));
    assert!(bot.sent().is_empty());
    assert_eq!(bot.robot.counters().asleep, 1);

    // Wakes at 2.5 s as after a reset: unregistered, broadcasting its MAC again.
    bot.run_ms(100, 10);
    assert!(!bot.robot.is_asleep());
    assert!(!bot.robot.is_registered());
    let sent = bot.sent();
    assert_eq!(sent.len(), 1);
    assert_eq!(sent[0].1["MAC"], "02:47:52:00:00:07");
}

#[test]
fn deep_sleep_needs_a_positive_duration() {
    let mut bot = Bot::registered();
    bot.server_sends(r#"{"msgType":45,"sleepDuration":0}"#);
    assert!(!bot.robot.is_asleep());
    assert_eq!(
        bot.sent_of(91)[0]["parameters"],
        "sleepDuration: out of range"
    );
}

/// Steps the cell in 1 s steps until `done`, returning the minutes taken.
fn minutes_until(
    cell: &mut LipoModel,
    load_amps: f32,
    charger: bool,
    done: impl Fn(&LipoModel) -> bool,
) -> f32 {
    for s in 0..4 * 3600 {
        if done(cell) {
            return s as f32 / 60.0;
        }
        cell.step(Duration::from_secs(1), load_amps, charger);
    }
    panic!("not done after 4 hours");
}

#[test]
fn forty_minutes_of_driving_per_charge() {
    let amps = load::robot_load_amps(
        WheelRps {
            left: 4.0,
            right: 4.0,
        },
        false,
    );
    let mut cell = LipoModel::new(1.0);
    let warning = minutes_until(&mut cell, amps, false, |c| c.terminal_volts() < 3.5);
    let empty = warning + minutes_until(&mut cell, amps, false, |c| c.is_depleted());
    assert!((39.0..=41.0).contains(&empty), "empty after {empty} min");
    assert!(
        (35.0..empty - 1.0).contains(&warning),
        "warning at {warning} min, empty at {empty}"
    );
    // Standing still lasts much longer.
    let mut idle = LipoModel::new(1.0);
    let idle_min = minutes_until(
        &mut idle,
        load::robot_load_amps(WheelRps::STOP, false),
        false,
        |c| c.is_depleted(),
    );
    assert!(idle_min > 150.0, "{idle_min}");
}

#[test]
fn forty_five_minutes_to_charge_from_empty() {
    let mut cell = LipoModel::new(0.0);
    let minutes = minutes_until(&mut cell, 0.6, true, |c| {
        c.charger() == ChargerStatus::Charged
    });
    assert!(
        (43.0..=47.0).contains(&minutes),
        "charged after {minutes} min"
    );
    assert!(cell.soc() > 0.95);
    assert!(cell.terminal_volts() > 4.1);
    // Leaving the charger goes back to discharging.
    cell.step(Duration::from_secs(1), 0.12, false);
    assert_eq!(cell.charger(), ChargerStatus::Unplugged);
    assert!(cell.current_amps() > 0.0);
}
