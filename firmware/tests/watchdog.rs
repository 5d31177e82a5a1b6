//! The 500 ms watchdog, on an injected clock: no sleeping, exact to the millisecond.

mod common;

use common::*;
use firmware::Drive;

const GO: &str = r#"{"msgType":3,"v":0.05,"w":0}"#;

fn moving(bot: &Bot) -> bool {
    let (l, r) = bot.wheels();
    l != 0.0 || r != 0.0
}

#[test]
fn stops_exactly_500_ms_after_the_last_message() {
    let mut bot = Bot::registered();
    bot.server_sends(GO);
    assert!(moving(&bot));
    bot.run_ms(499, 1);
    assert!(moving(&bot), "still moving at 499 ms");
    assert_eq!(bot.robot.counters().watchdog_stops, 0);
    bot.run_ms(1, 1);
    assert!(!moving(&bot), "stopped at 500 ms");
    assert_eq!(bot.robot.drive(), Drive::Stopped);
    assert_eq!(bot.robot.counters().watchdog_stops, 1);
    // Stays stopped, counted once.
    bot.run_ms(2000, 10);
    assert!(!moving(&bot));
    assert_eq!(bot.robot.counters().watchdog_stops, 1);
    // A new command moves it again.
    bot.server_sends(GO);
    assert!(moving(&bot));
}

#[test]
fn a_coarse_poll_stops_at_the_first_poll_past_the_deadline() {
    let mut bot = Bot::registered();
    bot.server_sends(GO);
    bot.advance_ms(300);
    bot.poll();
    assert!(moving(&bot));
    bot.advance_ms(250);
    bot.poll();
    assert!(!moving(&bot));
}

#[test]
fn commands_at_30_hz_keep_it_moving() {
    let mut bot = Bot::registered();
    for _ in 0..300 {
        bot.server_sends(GO);
        bot.run_ms(33, 1);
        assert!(moving(&bot));
    }
    assert_eq!(bot.robot.counters().watchdog_stops, 0);
}

#[test]
fn any_valid_message_from_the_server_resets_it() {
    let mut bot = Bot::registered();
    bot.server_sends(GO);
    for _ in 0..10 {
        bot.run_ms(400, 10);
        bot.server_sends(r#"{"msgType":22}"#);
    }
    assert!(moving(&bot), "battery queries kept the link alive");
    bot.run_ms(500, 10);
    assert!(!moving(&bot));
}

#[test]
fn invalid_messages_do_not_reset_it() {
    let mut bot = Bot::registered();
    bot.server_sends(GO);
    bot.run_ms(400, 10);
    bot.server_sends(r#"{"msgType":3,"v":"fast","w":0}"#);
    bot.server_sends(r#"{"msgType":3,"v":0.05"#);
    bot.server_sends(r#"{"msgType":99}"#);
    bot.deliver(STRANGER, GO.as_bytes());
    bot.poll();
    bot.run_ms(100, 10);
    assert!(!moving(&bot), "stopped 500 ms after the last valid message");
}

#[test]
fn applies_to_wheel_speeds_and_target_poses() {
    for cmd in [
        r#"{"msgType":5,"rpsL":1,"rpsR":1}"#,
        r#"{"msgType":2,"x":5,"y":0,"theta":0}"#,
    ] {
        let mut bot = Bot::registered();
        bot.server_sends(cmd);
        bot.run_ms(499, 1);
        assert!(moving(&bot), "{cmd}");
        bot.run_ms(1, 1);
        assert!(!moving(&bot), "{cmd}");
    }
}
