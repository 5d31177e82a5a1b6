use std::io::Cursor;
use std::time::Instant;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_record::schema::RunInfo;
use twin_record::{Compression, LogOptions, LogWriter, StepMessages};
const DURATION_S: f64 = 60.0;
include!("/tmp/scene_fn.rs");
fn main() {
    let scene = Scene::parse(&scene(100), "o.toml").unwrap();
    let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), 1).unwrap();
    let info = RunInfo::new(&scene, twin.model(), 1);
    let mut recs = Vec::new();
    let t = Instant::now();
    while !twin.is_finished() {
        recs.push(twin.step().clone());
    }
    println!("sim+clone {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let mut n = 0;
    for r in &recs {
        let m = StepMessages::from_record(r, &info);
        n += m.true_poses.poses.len();
    }
    println!("from_record {:.3} {n}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let mut w = LogWriter::new(
        Cursor::new(Vec::with_capacity(60 << 20)),
        &scene,
        info.clone(),
        LogOptions::default().compression(Compression::None),
    )
    .unwrap();
    for r in &recs {
        w.write_record(r).unwrap();
    }
    println!("prealloc None {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let mut w = LogWriter::new(
        std::io::BufWriter::new(std::fs::File::create("/tmp/prof.mcap").unwrap()),
        &scene,
        info.clone(),
        LogOptions::default().compression(Compression::None),
    )
    .unwrap();
    for r in &recs {
        w.write_record(r).unwrap();
    }
    w.finish(&twin.summary()).unwrap();
    println!("file None {:.3}", t.elapsed().as_secs_f64());
    for c in [Compression::None, Compression::Lz4, Compression::Zstd] {
        let t = Instant::now();
        let mut w = LogWriter::new(
            Cursor::new(Vec::new()),
            &scene,
            info.clone(),
            LogOptions::default().compression(c),
        )
        .unwrap();
        for r in &recs {
            w.write_record(r).unwrap();
        }
        let out = w.finish(&twin.summary()).unwrap().into_inner();
        println!(
            "{c:?}: write {:.3} s, {:.1} MB",
            t.elapsed().as_secs_f64(),
            out.len() as f64 / 1e6
        );
    }
}
