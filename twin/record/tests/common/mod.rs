//! A small run with contacts, written to memory.

#![allow(dead_code)]

use std::io::Cursor;

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{RunSummary, StepRecord, Twin};
use twin_core::scene::Scene;
use twin_record::schema::RunInfo;
use twin_record::{LogOptions, LogWriter};

/// Four robots: two drive into each other, one into a wall, one turns on
/// the spot; barriers off, so there are contacts and damage.
pub const SCENE: &str = r#"
name = "crash"
duration_s = 4.0
seed = 3
[arena]
boundary = [-0.6, 0.6, -0.4, 0.4]
[safety]
enabled = false
[[obstacles]]
point = [0.0, 0.3]
radius_m = 0.03
[[chargers]]
position = [0.4, -0.3]
[[robots]]
id = 1
pose = [-0.3, 0.0, 0.0]
[[robots]]
id = 2
pose = [0.3, 0.0, 3.14159]
[[robots]]
id = 5
kind = "physical"
pose = [0.0, -0.2, -1.5708]
[[robots]]
id = 7
pose = [0.4, 0.25, 0.0]
[controller.constant]
commands = [[0.15, 0.0], [0.15, 0.0], [0.1, 0.0], [0.0, 2.0]]
"#;

pub fn scene() -> Scene {
    Scene::parse(SCENE, "crash.toml").expect("test scene")
}

/// A run of the test scene: its records, summary, info and log bytes.
pub struct Run {
    pub records: Vec<StepRecord>,
    pub summary: RunSummary,
    pub info: RunInfo,
    pub bytes: Vec<u8>,
}

pub fn run_with(scene: &Scene, options: LogOptions, edit: impl Fn(&mut StepRecord)) -> Run {
    let mut twin = Twin::new(scene, &ControllerRegistry::builtin(), scene.seed).expect("twin");
    let info = RunInfo::new(scene, twin.model(), scene.seed);
    let mut log =
        LogWriter::new(Cursor::new(Vec::new()), scene, info.clone(), options).expect("log");
    let mut records = Vec::new();
    while !twin.is_finished() {
        let mut r = twin.step().clone();
        edit(&mut r);
        log.write_record(&r).expect("write step");
        records.push(r);
    }
    let summary = twin.summary();
    let bytes = log.finish(&summary).expect("finish").into_inner();
    Run {
        records,
        summary,
        info,
        bytes,
    }
}

pub fn run(options: LogOptions) -> Run {
    run_with(&scene(), options, |_| {})
}
