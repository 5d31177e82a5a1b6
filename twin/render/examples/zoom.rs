//! A close-up top view of a few robots, for eyeballing details:
//! `cargo run --release -p twin-render --example zoom -- OUT.png`.

use twin_render::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "zoom.png".into());
    let scene = SceneStatic::robotarium();
    let mut frame = demo::circling_robots(20, 60, 1.0 / 30.0).swap_remove(59);
    frame.robots[0].pose = Pose2::new(-0.9, -0.9, 0.3);
    frame.robots[0].in_contact = true;
    frame.robots[0].contact_points_m = vec![[-0.845, -0.9]];
    let fit = RectM {
        x_min_m: -1.1,
        x_max_m: -0.5,
        y_min_m: -1.05,
        y_max_m: -0.7,
    };
    let options = RenderOptions::new(1280, 720, View::Top(TopView { fit_m: fit }))
        .with_overlays(Overlays::all());
    Renderer::new(&scene, &options)?
        .render(&frame)?
        .save_png(out.as_ref())?;
    Ok(())
}
