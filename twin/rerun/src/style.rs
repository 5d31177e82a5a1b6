//! Colours and scales of the recordings.

use re_sdk_types::components::Color;
use re_sdk_types::datatypes::Rgba32;

/// Metres of arrow per N s of contact impulse.
pub const IMPULSE_SCALE_M_PER_NS: f64 = 10.0;
/// Metres of arrow per m/s of command velocity.
pub const VELOCITY_SCALE_M_PER_MPS: f64 = 1.0;
/// Length of a trajectory segment (s).
pub const TRAIL_SEGMENT_S: f64 = 0.5;
/// Radius of the charger discs (m).
pub const CHARGER_RADIUS_M: f32 = 0.05;

pub const BOUNDARY: Color = Color(Rgba32::from_rgb(60, 60, 60));
pub const OBSTACLE: Color = Color(Rgba32::from_rgb(140, 90, 50));
pub const CHARGER: Color = Color(Rgba32::from_unmultiplied_rgba(240, 200, 30, 160));
pub const NOMINAL: Color = Color(Rgba32::from_rgb(150, 150, 150));
pub const SAFE: Color = Color(Rgba32::from_rgb(30, 170, 60));
pub const CONTACT: Color = Color(Rgba32::from_rgb(220, 30, 30));
pub const ACTIVE: Color = Color(Rgba32::from_rgb(230, 120, 0));
pub const OBSERVED: Color = Color(Rgba32::from_rgb(20, 20, 20));

/// The colour of the robot with scene id `id`: hues spread by the golden
/// angle, so consecutive ids differ (the same rule and key as the video's,
/// `twin_render::Color::palette`).
#[must_use]
pub fn robot(id: u32) -> Color {
    let h = (f64::from(id) * 137.507_764) % 360.0;
    let [r, g, b] = hsv(h, 0.65, 0.9);
    Color::from_rgb(r, g, b)
}

/// The same colour, translucent.
#[must_use]
pub fn robot_translucent(id: u32, alpha: u8) -> Color {
    let [r, g, b, _] = robot(id).to_array();
    Color::from_unmultiplied_rgba(r, g, b, alpha)
}

fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let m = v - c;
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let u = |f: f64| ((f + m) * 255.0).round() as u8;
    [u(r), u(g), u(b)]
}
