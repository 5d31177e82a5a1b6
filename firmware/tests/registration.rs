//! Conformance: registration broadcast, msgType 44, radio report 92, heartbeat 97.

mod common;

use common::*;
use firmware::hal::{ChargerStatus, Destination, Network};
use firmware::robot::DEFAULT_SERVER_PORT;
use std::net::SocketAddrV4;

#[test]
fn broadcasts_mac_once_per_second_until_registered() {
    let mut bot = Bot::new();
    bot.poll();
    let sent = bot.sent();
    assert_eq!(sent.len(), 1);
    let (to, msg) = &sent[0];
    assert_eq!(
        *to,
        Destination::Broadcast {
            port: DEFAULT_SERVER_PORT
        }
    );
    assert_eq!(DEFAULT_SERVER_PORT, 4999);
    assert_eq!(keys(msg), ["MAC"]);
    assert_eq!(msg["MAC"], "02:47:52:00:00:07");

    bot.run_ms(990, 10);
    assert!(bot.sent().is_empty(), "nothing before one second");
    bot.run_ms(10, 10);
    assert_eq!(bot.sent().len(), 1, "again at one second");
    bot.run_ms(1000, 10);
    assert_eq!(bot.sent().len(), 1);

    bot.server_sends(&host_ip());
    assert!(bot.robot.is_registered());
    bot.sent();
    bot.run_ms(3000, 10);
    let broadcasts = bot
        .sent()
        .into_iter()
        .filter(|(to, _)| matches!(to, Destination::Broadcast { .. }))
        .count();
    assert_eq!(broadcasts, 0, "no broadcast once registered");
}

#[test]
fn host_ip_sets_server_network_and_sends_radio_report() {
    let mut bot = Bot::new();
    bot.poll();
    bot.sent();
    bot.server_sends(&host_ip());
    let server = bot.robot.server().expect("registered").clone();
    assert_eq!(server.host, *SERVER.ip());
    assert_eq!(server.send_to_port, SEND_TO);
    let joined: &Network = bot
        .robot
        .peripherals()
        .radio
        .joined
        .as_ref()
        .expect("joined");
    assert_eq!(joined.ssid.as_str(), "robotarium");
    assert_eq!(joined.passphrase.as_str(), "secret");
    assert_eq!(joined.channel, Some(11));
    assert_eq!(joined.receive_on_port, 4998);
    assert_eq!(bot.robot.counters().registrations, 1);

    let sent = bot.sent();
    let to_server = Destination::Unicast(SocketAddrV4::new(*SERVER.ip(), SEND_TO));
    assert!(sent.iter().all(|(to, _)| *to == to_server), "{sent:?}");
    let radio = &sent
        .iter()
        .find(|(_, v)| v["msgType"] == 92)
        .expect("radio report")
        .1;
    assert_eq!(
        keys(radio),
        ["channel", "msgType", "phyMode", "rssi", "ssid"]
    );
    assert_eq!(radio["channel"], 11, "the channel just joined");
    assert_eq!(radio["phyMode"], 3);
    assert_eq!(radio["rssi"], -42);
    assert_eq!(radio["ssid"], "robotarium");
    assert!(
        sent.iter().any(|(_, v)| v["msgType"] == 97),
        "first heartbeat right away"
    );
}

#[test]
fn host_ip_with_bad_fields_is_rejected_and_named() {
    for (json, field) in [
        (r#"{"msgType":44,"send_to":4999,"receive_on":4998}"#, "host"),
        (
            r#"{"msgType":44,"send_to":0,"receive_on":4998,"host":"10.0.0.5"}"#,
            "send_to",
        ),
        (
            r#"{"msgType":44,"send_to":4999,"receive_on":70000,"host":"10.0.0.5"}"#,
            "receive_on",
        ),
        (
            r#"{"msgType":44,"send_to":4999,"receive_on":4998,"host":"10.0.0.300"}"#,
            "host",
        ),
        (
            r#"{"msgType":44,"send_to":4999,"receive_on":4998,"host":"10.0.0.5","cha":15}"#,
            "cha",
        ),
    ] {
        let mut bot = Bot::new();
        bot.poll();
        bot.server_sends(json);
        assert!(!bot.robot.is_registered(), "{json}");
        assert_eq!(bot.robot.counters().bad_field, 1, "{json}");
        match firmware::Command::parse(json.as_bytes()) {
            Err(firmware::protocol::ParseError::Field(e)) => assert_eq!(e.field, field, "{json}"),
            other => panic!("{json}: {other:?}"),
        }
    }
}

#[test]
fn heartbeat_has_every_field_with_units() {
    let mut bot = Bot::registered();
    {
        let io = bot.robot.peripherals_mut();
        io.battery.reading.v_bat_volts = 3.95;
        io.battery.reading.i_bat_amps = -0.6;
        io.battery.reading.v_boost_volts = 4.9;
        io.battery.reading.charger = ChargerStatus::Charging;
        io.motors.telemetry.temp_l_degc = 31.5;
        io.motors.telemetry.temp_r_degc = 32.5;
        io.motors.telemetry.current_l_amps = 0.21;
        io.motors.telemetry.current_r_amps = 0.22;
    }
    // 20 velocity commands spread over one second: msgRecRate 20 per second.
    for _ in 0..20 {
        bot.server_sends(r#"{"msgType":3,"v":0.0314159265,"w":0}"#);
        bot.run_ms(50, 50);
    }
    let beats = bot.sent_of(97);
    assert_eq!(beats.len(), 1, "one heartbeat per second");
    let hb = &beats[0];
    assert_eq!(
        keys(hb),
        [
            "charging",
            "iBat",
            "iMotorL",
            "iMotorR",
            "msgRecRate",
            "msgType",
            "rpsL",
            "rpsR",
            "tempL",
            "tempR",
            "vBat",
            "vBoost"
        ]
    );
    let f = |k: &str| hb[k].as_f64().unwrap_or_else(|| panic!("{k} not a number"));
    assert!(close(f("vBat"), 3.95, 1e-6));
    assert!(close(f("iBat"), -0.6, 1e-6));
    assert!(close(f("vBoost"), 4.9, 1e-6));
    assert!(
        close(f("rpsL"), 1.0, 1e-5),
        "0.0314 m/s is one wheel rev/s: {}",
        f("rpsL")
    );
    assert!(close(f("rpsR"), 1.0, 1e-5));
    assert!(close(f("tempL"), 31.5, 1e-6) && close(f("tempR"), 32.5, 1e-6));
    assert!(close(f("iMotorL"), 0.21, 1e-6) && close(f("iMotorR"), 0.22, 1e-6));
    assert!(close(f("msgRecRate"), 20.0, 1e-3), "{}", f("msgRecRate"));
    assert_eq!(hb["charging"], true);
}

#[test]
fn heartbeat_period_is_one_second() {
    let mut bot = Bot::registered();
    bot.run_ms(999, 1);
    assert!(bot.sent_of(97).is_empty());
    bot.run_ms(1, 1);
    assert_eq!(bot.sent_of(97).len(), 1);
    // Polled only every 300 ms: still one per second on average, never two at once.
    let mut count = 0;
    for _ in 0..100 {
        bot.run_ms(300, 300);
        let n = bot.sent_of(97).len();
        assert!(n <= 1);
        count += n;
    }
    assert_eq!(count, 30);
}
