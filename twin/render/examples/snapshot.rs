//! Renders one frame of a synthetic 20-robot run in both views:
//! `cargo run --release -p twin-render --example snapshot -- OUT_DIR`.

use twin_render::{Overlays, RenderOptions, Renderer, SceneStatic, View, demo};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&out)?;
    let scene = SceneStatic::robotarium();
    let frames = demo::circling_robots(20, 60, 1.0 / 30.0);
    for (name, view, overlays) in [
        ("top.png", View::top(), Overlays::all()),
        ("camera.png", View::camera(), Overlays::none()),
    ] {
        let options = RenderOptions::new(1280, 720, view).with_overlays(overlays);
        let mut r = Renderer::new(&scene, &options)?;
        println!("{name}: {}", r.gpu().describe());
        r.render(&frames[59])?.save_png(&out.join(name))?;
    }
    Ok(())
}
