//! Batteries and chargers in the twin (issue 15, items 1-2): the firmware's
//! cell, drained by what the motors do and charged on the pads, seen through
//! the twin's pipeline (step records and the run summary).
//!
//! The paper gives 400 mAh, "up to 40 minutes" of driving and "about 45
//! minutes" to recharge. Hours are simulated with 0.1 s steps (the cell
//! model solves its equations exactly over any step, so the step length
//! does not change the figures beyond one step).

use twin_core::battery::{ChargerState, PowerEventKind};
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;

fn twin(text: &str) -> Twin {
    let scene = Scene::parse(text, "battery.toml").unwrap_or_else(|e| panic!("{e}"));
    Twin::new(&scene, &ControllerRegistry::builtin(), 1).unwrap()
}

/// A robot driving a circle of 0.4 m at 0.2 m/s (the GRITSBot X's top speed
/// is 0.2 m/s) until its cell is flat, then 5 more minutes.
#[test]
fn drains_in_about_40_minutes_of_driving_then_stops_and_is_reported() {
    let mut t = twin(
        r#"
duration_s = 3000.0
dt_s = 0.1
[noise]
enabled = false
[[robots]]
id = 0
pose = [0.0, -0.4, 0.0]
soc = 1.0
[controller.constant]
commands = [[0.2, 0.5]]
"#,
    );
    // Where it was when cut off, and 10 s later (its wheels spin down
    // under the model's acceleration limit, then it stands).
    let (mut cut_at_s, mut at_cut, mut later) = (None, None, None);
    while !t.is_finished() {
        let r = t.step();
        let end_s = r.time_s + 0.1;
        if r.power_events
            .iter()
            .any(|e| e.kind == PowerEventKind::CutOff)
        {
            cut_at_s = Some(end_s);
            at_cut = Some(r.poses_after[0]);
            assert!(r.battery[0].cut_off);
        }
        if cut_at_s.is_some_and(|c| (end_s - c - 10.0).abs() < 0.05) {
            later = Some(r.poses_after[0]);
        }
    }
    let (at_cut, later) = (at_cut.expect("the cell went flat"), later.unwrap());
    let coast_m = (later[0] - at_cut[0]).hypot(later[1] - at_cut[1]);
    assert!(coast_m < 0.05, "coasts {coast_m} m after the cut-off");
    let s = t.summary();
    let b = s.robots[0].battery.as_ref().expect("batteries are on");
    let cut_min = cut_at_s.expect("the cell went flat") / 60.0;
    eprintln!("drained flat after {cut_min:.1} min of driving");
    assert!((36.0..=46.0).contains(&cut_min), "{cut_min} min");
    assert_eq!(b.cut_off_at_s.map(|s| s / 60.0), Some(cut_min));
    assert!(b.final_soc < 0.02 && b.min_soc < 0.02, "{b:?}");
    let end = s.robots[0].final_pose;
    assert_eq!(end[..2], later[..2], "a cut-off robot does not move");
}

/// A flat robot on a pad charges with the firmware's curve: "charging",
/// then "charged" after about 45 minutes, and it runs again.
#[test]
fn recharges_in_about_45_minutes_on_a_pad() {
    let mut t = twin(
        r#"
duration_s = 3600.0
dt_s = 0.1
[noise]
enabled = false
[[robots]]
id = 0
pose = [0.0, -0.945, 1.5707963]
soc = 0.0
[[chargers]]
position = [0.0, -0.945]
[controller.constant]
commands = [[0.0, 0.0]]
"#,
    );
    let (mut charging_at, mut charged_at, mut revived) = (None, None, false);
    while !t.is_finished() {
        let r = t.step();
        let end = r.time_s + 0.1;
        for e in &r.power_events {
            match e.kind {
                PowerEventKind::Charging => charging_at = charging_at.or(Some(end)),
                PowerEventKind::Charged => charged_at = charged_at.or(Some(end)),
                PowerEventKind::Revived => revived = true,
                _ => {}
            }
        }
    }
    let charging_at = charging_at.expect("status \"charging\"");
    assert!(
        charging_at <= 1.0,
        "reports charging at once: {charging_at} s"
    );
    let full_min = charged_at.expect("status \"charged\"") / 60.0;
    eprintln!("recharged from flat in {full_min:.1} min");
    assert!((40.0..=50.0).contains(&full_min), "{full_min} min");
    assert!(revived, "power brings a cut-off robot back");
    let s = t.summary();
    let b = s.robots[0].battery.as_ref().unwrap();
    assert_eq!(b.charger, ChargerState::Charged);
    assert!(b.final_soc > 0.97, "{b:?}");
    assert!((b.charging_s / 60.0 - full_min).abs() < 0.1, "{b:?}");
}

/// The default alignment tolerance is 2 cm: 1.5 cm off charges, 3 cm off
/// does not (no power, no status), a faulty pad says "charging failed".
#[test]
fn off_the_pad_by_more_than_the_tolerance_does_not_charge() {
    let scene = |dx: f64, faulty: bool| {
        format!(
            r#"
duration_s = 60.0
dt_s = 0.1
[noise]
enabled = false
[[robots]]
id = 0
pose = [{dx}, -0.945, 1.5707963]
soc = 0.5
[[chargers]]
position = [0.0, -0.945]
faulty = {faulty}
[controller.constant]
commands = [[0.0, 0.0]]
"#
        )
    };
    let run = |text: String| {
        let mut t = twin(&text);
        let mut texts = Vec::new();
        while !t.is_finished() {
            let r = t.step();
            texts.extend(r.power_events.iter().map(|e| e.kind.text()));
        }
        (t.summary().robots[0].battery.clone().unwrap(), texts)
    };
    let (near, said) = run(scene(0.015, false));
    assert_eq!(near.charger, ChargerState::Charging);
    assert!(near.final_soc > 0.5, "{near:?}");
    assert_eq!(said, ["charging"]);

    let (off, said) = run(scene(0.03, false));
    assert_eq!(off.charger, ChargerState::Unplugged);
    assert!(off.final_soc < 0.5, "it only drains: {off:?}");
    assert_eq!(off.charging_s, 0.0);
    assert!(said.is_empty(), "{said:?}");

    let (bad, said) = run(scene(0.0, true));
    assert_eq!(bad.charger, ChargerState::Fault);
    assert!(bad.final_soc <= 0.5, "{bad:?}");
    assert_eq!(said, ["charging failed"]);
}

/// Scenes can turn batteries off: no battery state at all.
#[test]
fn batteries_off_record_nothing() {
    let mut t = twin(
        r#"
duration_s = 1.0
[battery]
enabled = false
[[robots]]
id = 0
pose = [0.0, 0.0, 0.0]
[controller.constant]
commands = [[0.1, 0.0]]
"#,
    );
    let r = t.step();
    assert!(r.battery.is_empty() && r.power_events.is_empty());
    assert!(t.batteries().is_none());
    assert!(t.summary().robots[0].battery.is_none());
}
