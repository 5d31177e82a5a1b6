//! Colours and scales of the recordings.

use re_sdk_types::components::Color;
use re_sdk_types::datatypes::Rgba32;
use twin_core::RobotId;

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

/// The colour of the robot with scene id `id`: the twin's one palette
/// (`twin_style::robot_rgb`), the same as the video's.
#[must_use]
pub fn robot(id: RobotId) -> Color {
    let [r, g, b] = twin_style::robot_rgb(id.get());
    Color::from_rgb(r, g, b)
}

/// The same colour, translucent.
#[must_use]
pub fn robot_translucent(id: RobotId, alpha: u8) -> Color {
    let [r, g, b, _] = robot(id).to_array();
    Color::from_unmultiplied_rgba(r, g, b, alpha)
}
