//! A log reads back as what was written: the scene byte for byte, the run,
//! every step as the live frame, the end; the same run gives the same bytes.

mod common;

use common::{SCENE, run, run_with, scene};
use twin_record::schema::{Body, LogLevel};
use twin_record::{Frame, LogOptions, LogReader, ReadError};

#[test]
fn every_frame_reads_back_as_the_live_frame() {
    let run = run(LogOptions::default());
    let log = LogReader::from_bytes(run.bytes.clone()).unwrap();
    assert!(log.is_complete());
    assert_eq!(log.scene_text(), SCENE);
    assert_eq!(log.info(), &run.info);
    assert_eq!(log.metadata()["seed"], "3");
    assert_eq!(log.scene().unwrap().robots.len(), 4);
    let mut frames = log.frames();
    let mut n = 0;
    for (frame, record) in frames.by_ref().zip(&run.records) {
        let frame = frame.unwrap();
        assert_eq!(
            frame,
            Frame::from_record(record, &run.info),
            "step {}",
            record.step
        );
        n += 1;
    }
    assert_eq!(n, run.records.len());
    assert!(frames.next().is_none());
    let end = frames.run_end().expect("the run's end");
    assert_eq!(end.steps, 120);
    assert_eq!(end.robots[2].final_pose, run.summary.robots[2].final_pose);
    let events = frames.check_events();
    assert_eq!(events.last().unwrap().message, run.summary.verdict.message);
    assert!(frames.stopped_early().is_none());
}

#[test]
fn poses_commands_contacts_and_damage_are_the_runs() {
    let run = run(LogOptions::default());
    let log = LogReader::from_bytes(run.bytes).unwrap();
    let frames: Vec<Frame<'static>> = log.frames().map(Result::unwrap).collect();
    let mut contacts = 0;
    for (f, r) in frames.iter().zip(&run.records) {
        for (a, b) in f.true_poses.iter().zip(&r.true_poses) {
            assert_eq!((a[0], a[1]), (b[0], b[1]));
            let d = (a[2] - b[2]).rem_euclid(std::f64::consts::TAU);
            assert!(
                !(1e-12..=std::f64::consts::TAU - 1e-12).contains(&d),
                "heading {a:?} vs {b:?}"
            );
        }
        assert_eq!(&*f.commands.safe, &r.safe[..]);
        assert_eq!(&*f.commands.applied, &r.applied[..]);
        assert_eq!(&*f.damage.increment_j, &r.damage_increment_j[..]);
        assert_eq!(f.contacts.contacts.len(), r.contacts.len());
        contacts += f.contacts.contacts.len();
    }
    assert!(contacts > 0, "the test scene has contacts");
    let last = frames.last().unwrap();
    assert!(last.damage.total_damage_j > 0.0);
    assert_eq!(last.damage.total_damage_j, run.summary.damage_j);
    assert_eq!(
        last.damage.experiment_safety_score,
        run.summary.safety_score
    );
    assert!(
        frames
            .iter()
            .flat_map(|f| f.contacts.contacts.iter())
            .any(|c| c.b == Body::Wall || c.a == Body::Wall),
        "a robot hits the wall"
    );
}

#[test]
fn same_scene_same_seed_same_bytes() {
    let a = run(LogOptions::default().without_stage_times());
    let b = run(LogOptions::default().without_stage_times());
    // The data section (every record up to the summary) is bit-identical;
    // mcap-rs writes the summary's channel records in hash-map order, so
    // that section is compared by content.
    let data_end = mcap::read::footer(&a.bytes).unwrap().summary_start as usize;
    assert_eq!(a.bytes.len(), b.bytes.len());
    assert!(
        a.bytes[..data_end] == b.bytes[..data_end],
        "the data sections differ"
    );
    let (sa, sb) = (
        mcap::Summary::read(&a.bytes).unwrap().unwrap(),
        mcap::Summary::read(&b.bytes).unwrap().unwrap(),
    );
    assert_eq!(sa.stats, sb.stats);
    assert_eq!(sa.chunk_indexes, sb.chunk_indexes);
    assert_eq!(sa.channels, sb.channels);
    assert_eq!(sa.schemas, sb.schemas);
    let log = LogReader::from_bytes(a.bytes).unwrap();
    assert!(log.frames().all(|f| f.unwrap().stage_times.is_none()));
}

#[test]
fn every_compression_reads_back() {
    use twin_record::Compression;
    for c in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let run = run(LogOptions::default().compression(c));
        let log = LogReader::from_bytes(run.bytes).unwrap();
        assert_eq!(log.frames().count(), 120, "{c:?}");
    }
}

#[test]
fn non_finite_commands_read_back_as_they_were() {
    let run = run_with(&scene(), LogOptions::default(), |r| {
        if r.step == 10 {
            r.raw_commands[1] = [f64::NAN, f64::INFINITY];
            r.nominal[1] = [f64::NAN, 0.5];
        }
    });
    let log = LogReader::from_bytes(run.bytes).unwrap();
    let f = log.frames().nth(10).unwrap().unwrap();
    assert!(f.commands.raw[1][0].is_nan());
    assert_eq!(f.commands.raw[1][1], f64::INFINITY);
    assert!(f.commands.nominal[1][0].is_nan());
    assert_eq!(f.commands.nominal[1][1], 0.5);
}

#[test]
fn check_events_carry_the_verdict() {
    let run = run(LogOptions::default());
    let log = LogReader::from_bytes(run.bytes).unwrap();
    let (end, events) = log.end().unwrap();
    let end = end.unwrap();
    assert_eq!(end.verdict.errors.len(), run.summary.verdict.errors.len());
    let errors = events.iter().filter(|e| e.level == LogLevel::Error).count();
    assert!(errors >= end.verdict.errors.len());
}

#[test]
fn not_a_log_is_an_error_that_says_so() {
    let e = LogReader::from_bytes(b"hello, world".to_vec()).unwrap_err();
    assert!(matches!(e, ReadError::NotMcap(_)), "{e}");
    let e = LogReader::open("/nonexistent/run.mcap").unwrap_err();
    assert!(e.to_string().contains("/nonexistent/run.mcap"), "{e}");
}

/// With barriers on, the log carries the filter's activity as the run had
/// it: which rows were active, which robots were modified, `|u* - u_hat|`.
#[test]
fn barrier_activity_is_the_runs() {
    let text = common::SCENE.replace("enabled = false", "enabled = true");
    let scene = twin_core::scene::Scene::parse(&text, "crash.toml").unwrap();
    let run = common::run_with(&scene, LogOptions::default(), |_| {});
    let log = LogReader::from_bytes(run.bytes).unwrap();
    let mut pairs = 0;
    let mut kinds = std::collections::BTreeSet::new();
    for (f, r) in log.frames().map(Result::unwrap).zip(&run.records) {
        assert_eq!(
            f.barrier.active.len(),
            r.active_constraints.len(),
            "step {}",
            f.step
        );
        for (a, b) in f.barrier.active.iter().zip(&r.active_constraints) {
            assert_eq!(a.kind, b.kind.name());
            assert_eq!(a.i as usize, b.robot);
            assert_eq!(a.j.map(|j| j as usize), b.other);
            kinds.insert(a.kind.clone());
            if a.kind == "pair" {
                pairs += 1;
                assert!(a.j.unwrap() > a.i);
            }
        }
        assert_eq!(&*f.barrier.modified, &r.modified[..]);
        assert_eq!(&*f.barrier.deviation_mps, &r.deviation_mps[..]);
    }
    // Robots 1 and 2 drive head on: the pair row binds; robot 7 nears a wall.
    assert!(pairs > 0, "no active pair row in {kinds:?}");
    assert!(kinds.contains("boundary"), "{kinds:?}");
}
