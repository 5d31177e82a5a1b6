//! Property tests: no datagram makes the robot panic, every datagram is counted in
//! exactly one class, the JSON reader agrees with serde_json, and both codecs
//! round-trip.

mod common;

use common::*;
use firmware::hal::Rgb;
use firmware::pose::Pose;
use firmware::protocol::json::parse_object;
use firmware::protocol::{Command, MAX_DATAGRAM_LEN, ParseError};
use proptest::prelude::*;

/// Valid messages to mutate.
const SEEDS: &[&str] = &[
    r#"{"msgType":3,"v":0.05,"w":-0.5}"#,
    r#"{"msgType":4,"vMax":0.1,"wMax":360}"#,
    r#"{"msgType":5,"rpsL":1.5,"rpsR":-2}"#,
    r#"{"msgType":6,"rpsMax":4}"#,
    r#"{"msgType":7,"r":1,"g":2,"b":3}"#,
    r#"{"msgType":1,"x":0.1,"y":0.2,"theta":3.1}"#,
    r#"{"msgType":2,"x":-0.1,"y":0.2,"theta":-3.1}"#,
    r#"{"msgType":22}"#,
    r#"{"msgType":23}"#,
    r#"{"msgType":45,"sleepDuration":1e-3}"#,
    r#"{"msgType":153}"#,
    r#"{"msgType":44,"send_to":4999,"receive_on":4998,"host":"10.0.0.5","ap":"a\"p","pass":"\u00e9","cha":6}"#,
];

/// JSON-ish token soup: mostly near-valid structure, so the parser's deep paths run.
fn token_soup() -> impl Strategy<Value = Vec<u8>> {
    let tokens = prop::sample::select(vec![
        "{",
        "}",
        "[",
        "]",
        ":",
        ",",
        "\"",
        "\\",
        "\\u",
        "\\ud83d",
        "\\ude00",
        "0",
        "1",
        "-",
        ".",
        "e",
        "E",
        "+",
        "true",
        "false",
        "null",
        " ",
        "\"msgType\"",
        "\"v\"",
        "\"w\"",
        "3",
        "44",
        "153",
        "0.05",
        "\"host\"",
        "\"10.0.0.5\"",
        "\u{e9}",
        "\n",
        "\"rpsMax\"",
        "1e999",
        "\u{1}",
    ]);
    prop::collection::vec(tokens, 0..40).prop_map(|t| t.concat().into_bytes())
}

fn mutated_seed() -> impl Strategy<Value = Vec<u8>> {
    (
        prop::sample::select(SEEDS),
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0..3u8), 1..6),
    )
        .prop_map(|(seed, edits)| {
            let mut b = seed.as_bytes().to_vec();
            for (at, byte, op) in edits {
                if b.is_empty() {
                    b.push(byte);
                    continue;
                }
                let i = at.index(b.len());
                match op {
                    0 => b[i] = byte,
                    1 => b.insert(i, byte),
                    _ => {
                        b.remove(i);
                    }
                }
            }
            b
        })
}

/// A valid message cut short.
fn truncated_seed() -> impl Strategy<Value = Vec<u8>> {
    (prop::sample::select(SEEDS), any::<prop::sample::Index>())
        .prop_map(|(seed, cut)| seed.as_bytes()[..cut.index(seed.len())].to_vec())
}

/// A well-formed message with any `msgType` and a few plausible fields.
fn any_msg_type() -> impl Strategy<Value = Vec<u8>> {
    (any::<u16>(), -2.0f32..2.0).prop_map(|(t, x)| {
        format!(r#"{{"msgType":{t},"v":{x},"rpsMax":{x},"r":1,"g":2,"b":3}}"#).into_bytes()
    })
}

fn any_datagram() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        truncated_seed(),
        any_msg_type(),
        prop::collection::vec(any::<u8>(), 0..64),
        prop::collection::vec(any::<u8>(), 400..1200),
        token_soup(),
        mutated_seed(),
        prop::sample::select(SEEDS).prop_map(|s| s.as_bytes().to_vec()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 4_000,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Batches of datagrams into a registered robot: no panic, all counted once.
    #[test]
    fn every_datagram_is_counted_once(batch in prop::collection::vec(any_datagram(), 1..12)) {
        let mut bot = Bot::registered();
        let before = *bot.robot.counters();
        for d in &batch {
            bot.deliver(SERVER, d);
            bot.poll();
            bot.advance_ms(7);
        }
        let c = *bot.robot.counters();
        prop_assert_eq!(c.datagrams - before.datagrams, batch.len() as u32);
        prop_assert_eq!(c.classified(), c.datagrams);
        let oversized = batch.iter().filter(|d| d.len() > MAX_DATAGRAM_LEN).count() as u32;
        // Each oversized datagram is counted as oversized, unless a deep-sleep command
        // came first and the robot was asleep.
        let oversized_counted = c.oversized - before.oversized;
        prop_assert!(oversized_counted <= oversized);
        prop_assert!(oversized_counted + (c.asleep - before.asleep) >= oversized);
        // Whatever it sent is valid JSON (common::sent panics otherwise).
        bot.sent();
    }

    /// Every strict prefix of a valid message is classified as truncated.
    #[test]
    fn prefixes_are_truncated(seed in prop::sample::select(SEEDS), cut in any::<prop::sample::Index>()) {
        let bytes = seed.as_bytes();
        let n = cut.index(bytes.len());
        prop_assert_eq!(
            Command::parse(&bytes[..n]),
            Err(ParseError::Json(firmware::protocol::json::JsonError::Truncated))
        );
    }

    /// Whatever the flat reader accepts, serde_json accepts too, with the same keys.
    #[test]
    fn reader_is_sound_against_serde_json(bytes in prop_oneof![token_soup(), mutated_seed()]) {
        if let Ok(obj) = parse_object(&bytes) {
            let v: serde_json::Value = serde_json::from_slice(&bytes)
                .map_err(|e| TestCaseError::fail(format!("serde_json rejects what we accept: {e}")))?;
            let map = v.as_object().ok_or_else(|| TestCaseError::fail("not an object"))?;
            prop_assert_eq!(map.len(), obj.len());
            for (k, _) in obj.iter() {
                let key: String = k.chars().collect();
                prop_assert!(map.contains_key(&key), "missing {}", key);
            }
        }
    }

    /// Flat objects written by serde_json read back with the same values.
    #[test]
    fn reader_is_complete_against_serde_json(
        fields in prop::collection::btree_map("[a-zA-Z\u{e9}\"\\\\/\n\u{1F600}]{0,6}", prop_oneof![
            any::<f64>().prop_filter("finite", |x| x.is_finite()).prop_map(serde_json::Value::from),
            any::<i64>().prop_map(serde_json::Value::from),
            any::<bool>().prop_map(serde_json::Value::from),
            Just(serde_json::Value::Null),
            "[ -~\u{e9}\u{1F600}\n\t]{0,12}".prop_map(serde_json::Value::from),
        ], 0..16)
    ) {
        let text = serde_json::to_string(&fields).unwrap();
        let obj = parse_object(text.as_bytes()).map_err(|e| TestCaseError::fail(format!("{e:?} on {text}")))?;
        prop_assert_eq!(obj.len(), fields.len());
        for (k, v) in &fields {
            let got = obj.get(k).ok_or_else(|| TestCaseError::fail(format!("no {k:?}")))?;
            use firmware::protocol::json::Value as J;
            match (v, got) {
                (serde_json::Value::Null, J::Null) => {}
                (serde_json::Value::Bool(a), J::Bool(b)) => prop_assert_eq!(*a, b),
                (serde_json::Value::Number(a), J::Number(b)) => {
                    prop_assert_eq!(a.as_f64().unwrap(), b.parse::<f64>().unwrap())
                }
                (serde_json::Value::String(a), J::Str(b)) => prop_assert_eq!(a.clone(), b.chars().collect::<String>()),
                (a, b) => prop_assert!(false, "{:?} read as {:?}", a, b),
            }
        }
    }

    /// Commands encode to JSON that parses back to the same command.
    #[test]
    fn commands_round_trip(cmd in command()) {
        let mut buf = [0u8; 512];
        let n = cmd.encode(&mut buf).unwrap();
        prop_assert_eq!(Command::parse(&buf[..n]), Ok(cmd.clone()));
        // And serde_json agrees on the wire form.
        let v: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
        prop_assert_eq!(v["msgType"].as_u64(), Some(cmd.msg_type().code() as u64));
    }
}

fn finite() -> impl Strategy<Value = f32> {
    prop_oneof![
        -10.0f32..10.0,
        any::<f32>().prop_filter("finite", |x| x.is_finite())
    ]
}

fn pose() -> impl Strategy<Value = Pose> {
    (finite(), finite(), finite()).prop_map(|(x_m, y_m, theta_rad)| Pose {
        x_m,
        y_m,
        theta_rad,
    })
}

fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        pose().prop_map(Command::SetCurrentPose),
        pose().prop_map(Command::SetTargetPose),
        (finite(), finite()).prop_map(|(v_mps, w_radps)| Command::SetVelocities { v_mps, w_radps }),
        (0.0f32..1.0, 0.0f32..1000.0).prop_map(|(v_max_mps, w_max_degps)| {
            Command::SetVelocitiesMax {
                v_max_mps,
                w_max_degps,
            }
        }),
        (finite(), finite()).prop_map(|(rps_l, rps_r)| Command::SetRps { rps_l, rps_r }),
        (0.0f32..100.0).prop_map(|rps_max| Command::SetRpsMax { rps_max }),
        any::<(u8, u8, u8)>().prop_map(|(r, g, b)| Command::SetLedRgb(Rgb { r, g, b })),
        Just(Command::GetBattVolt),
        Just(Command::GetBattEmpty),
        (1e-3f32..1e4).prop_map(|duration_secs| Command::DeepSleep { duration_secs }),
        Just(Command::StopAllRobots),
    ]
}

#[test]
fn oversized_datagrams_are_counted_unread() {
    let mut bot = Bot::registered();
    let mut big = br#"{"msgType":3,"v":0.05,"w":0,"pad":""#.to_vec();
    big.resize(MAX_DATAGRAM_LEN + 1, b'x');
    big.extend_from_slice(b"\"}");
    bot.deliver(SERVER, &big);
    bot.poll();
    assert_eq!(bot.robot.counters().oversized, 1);
    assert_eq!(bot.wheels(), (0.0, 0.0));
    let e = bot.sent_of(91);
    assert_eq!(e[0]["msg"], "oversized message");
}

#[test]
fn error_replies_are_rate_limited_but_all_counted() {
    let mut bot = Bot::registered();
    for _ in 0..10 {
        bot.deliver(SERVER, b"garbage");
        bot.poll();
        bot.advance_ms(20);
    }
    let c = bot.robot.counters();
    assert_eq!(c.malformed, 10);
    assert_eq!(bot.sent_of(91).len(), 1, "one reply per 200 ms");
    assert_eq!(bot.robot.counters().errors_suppressed, 9);
}

/// 20 000 generated datagrams into one robot (woken and re-registered whenever a
/// deep-sleep command put it to sleep): every class of the counters is reached, so the generators really
/// cover the malformed, truncated, oversized and valid paths.
#[test]
fn generators_reach_every_class() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = any_datagram();
    let mut bot = Bot::registered();
    for _ in 0..20_000 {
        let d = strategy.new_tree(&mut runner).unwrap().current();
        bot.deliver(SERVER, &d);
        bot.poll();
        bot.advance_ms(3);
        if bot.robot.is_asleep() {
            bot.robot.reboot();
        }
        if !bot.robot.is_registered() {
            bot.server_sends(&host_ip());
        }
        bot.sent();
    }
    let c = *bot.robot.counters();
    eprintln!("{c:?}");
    assert_eq!(c.classified(), c.datagrams);
    for (name, n) in [
        ("accepted", c.accepted),
        ("oversized", c.oversized),
        ("truncated", c.truncated),
        ("malformed", c.malformed),
        ("unknown_type", c.unknown_type),
        ("bad_field", c.bad_field),
    ] {
        assert!(n >= 100, "{name} reached only {n} times: {c:?}");
    }
}
