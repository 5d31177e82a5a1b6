use std::time::Instant;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_record::schema::RunInfo;
use twin_record::{EncodedStep, StepMessages};
const DURATION_S: f64 = 60.0;
include!("/tmp/scene_fn.rs");
fn main() {
    let scene = Scene::parse(&scene(100), "o.toml").unwrap();
    let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), 1).unwrap();
    let info = RunInfo::new(&scene, twin.model(), 1);
    let mut recs = Vec::new();
    while !twin.is_finished() {
        recs.push(twin.step().clone());
    }
    let mut e = EncodedStep::default();
    let t = Instant::now();
    let reps = std::env::args().nth(1).map_or(20, |a| a.parse().unwrap());
    for _ in 0..reps {
        for r in &recs {
            let m = StepMessages::from_record(r, &info);
            e.encode(&m, true);
        }
    }
    println!(
        "from_record+encode per step {:.2} us",
        t.elapsed().as_secs_f64() / reps as f64 / recs.len() as f64 * 1e6
    );
}
