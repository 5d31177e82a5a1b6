//! Scratch timing probe (not part of the API): render_to_texture cost per scene variant.
use std::time::Instant;
use twin_render::*;

fn time(name: &str, scene: &SceneStatic, opts: &RenderOptions, frames: &[FrameState]) {
    let mut r = Renderer::new(scene, opts).unwrap();
    for f in frames.iter().take(5) {
        r.render_to_texture(f).unwrap();
    }
    let t = Instant::now();
    for f in frames {
        r.render_to_texture(f).unwrap();
    }
    println!(
        "{name:<40} {:6.2} ms/frame",
        t.elapsed().as_secs_f64() * 1e3 / frames.len() as f64
    );
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("dump") {
        return dump_raw();
    }
    let log = demo::circling_robots(20, 60, 1.0 / 30.0);
    let empty: Vec<FrameState> = (0..60).map(|_| FrameState::default()).collect();
    let scene = SceneStatic::robotarium();
    let top = RenderOptions::new(1280, 720, View::top());
    time(
        "empty frame, no overlays",
        &scene,
        &top.with_overlays(Overlays::none()),
        &empty,
    );
    time(
        "20 robots, no overlays",
        &scene,
        &top.with_overlays(Overlays::none()),
        &log,
    );
    time("20 robots, default overlays", &scene, &top, &log);
    time(
        "20 robots, all overlays",
        &scene,
        &top.with_overlays(Overlays::all()),
        &log,
    );
    let cam = RenderOptions::new(1280, 720, View::camera()).with_overlays(Overlays::none());
    time("camera: empty", &scene, &cam, &empty);
    time("camera: 20 robots", &scene, &cam, &log);
}

/// Writes 150 raw RGBA frames of the default top view to /tmp/twin_raw.rgba (encoder tests).
#[allow(dead_code)]
pub fn dump_raw() {
    use std::io::Write;
    let log = demo::circling_robots(20, 150, 1.0 / 30.0);
    let mut r = Renderer::new(&SceneStatic::robotarium(), &RenderOptions::default()).unwrap();
    let mut f = std::fs::File::create("/tmp/twin_raw.rgba").unwrap();
    for s in &log {
        f.write_all(&r.render(s).unwrap().rgba).unwrap();
    }
}
