//! The twin's look, shared by the video (`twin-render`) and the rerun
//! recordings (`twin-rerun`), so both colour a robot the same.
//!
//! # Layout
//! - [`robot_rgb`]: the colour of a robot, keyed by its scene id.

/// The colour of the robot with scene id `id`, sRGB: hues spread by the
/// golden angle (137.5 degrees) at saturation 0.65 and value 0.9, so that
/// consecutive ids differ.
#[must_use]
pub fn robot_rgb(id: u32) -> [u8; 3] {
    let hue = (f64::from(id) * 137.507_764) % 360.0;
    let (s, v) = (0.65, 0.9);
    let c = v * s;
    let h = hue / 60.0;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    let to8 = |f: f64| ((f + m) * 255.0).round() as u8;
    [to8(r), to8(g), to8(b)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Id 0 has hue 0: (0.9, 0.315, 0.315) -> (230, 80, 80); id 1 has hue
    /// 137.5 (green-cyan): g is the largest channel.
    #[test]
    fn palette_by_hand() {
        assert_eq!(robot_rgb(0), [230, 80, 80]);
        let [r, g, b] = robot_rgb(1);
        assert!(g > r && g > b, "{r} {g} {b}");
        assert_ne!(robot_rgb(2), robot_rgb(3));
    }
}
