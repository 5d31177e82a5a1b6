//! GRITSBots from above: outline and body disc, virtual-robot dashes, wheels, heading
//! triangle, LEDs, white quiet zone and ArUco marker. Each part is drawn for every robot
//! before the next part, so all robots take about ten draws (robots overlap only in a
//! collision, where this order shows one robot's parts over the other's).

use crate::aruco::{marker_code, marker_up_rad};
use crate::draw::palette;
use crate::scene::{Color, RobotKind, RobotState, SceneStatic};
use crate::shapes::ShapeList;

/// Pushes all robots' shapes; returns how many had a marker id the dictionary lacks.
pub fn draw_robots(
    out: &mut ShapeList,
    robots: &[&RobotState],
    scene: &SceneStatic,
    px: f64,
) -> u32 {
    let radius = 0.5 * scene.robot_diameter_m;
    let alpha = |r: &RobotState| {
        if r.kind == RobotKind::Virtual {
            0.45
        } else {
            1.0
        }
    };
    // In robot frame, in units of the radius.
    let at = |r: &RobotState, x: f64, y: f64| r.pose.world_from_robot([x * radius, y * radius]);
    let centre = |r: &RobotState| [r.pose.x_m, r.pose.y_m];
    for r in robots {
        out.disc(centre(r), radius, palette::OUTLINE.fade(alpha(r)));
    }
    for r in robots {
        out.disc(centre(r), radius - 1.5 * px, r.color.fade(alpha(r)));
    }
    for r in robots.iter().filter(|r| r.kind == RobotKind::Virtual) {
        out.ring(
            centre(r),
            radius + 1.5 * px,
            2.0 * px,
            palette::VIRTUAL_EDGE,
            12,
            0.0,
        );
    }
    for r in robots {
        for side in [-1.0, 1.0] {
            let half = [0.29 * radius, 0.09 * radius];
            out.rect(
                at(r, 0.0, side * 0.8),
                r.pose.theta_rad,
                half,
                0.04 * radius,
                palette::WHEEL.fade(alpha(r)),
            );
        }
    }
    for r in robots {
        let half = [0.16 * radius, 0.2 * radius];
        out.triangle(
            at(r, 0.79, 0.0),
            r.pose.theta_rad,
            half,
            palette::OUTLINE.fade(alpha(r)),
        );
    }
    let leds = |r: &'_ RobotState| {
        let a = alpha(r);
        r.leds
            .into_iter()
            .zip([0.56, -0.56])
            .map(move |(led, y)| (led, y, a))
    };
    for r in robots {
        for (led, y, a) in leds(r).filter(|(led, _, _)| led.a > 0) {
            out.glow(at(r, 0.62, y), 0.4 * radius, led.fade(0.8 * a));
        }
    }
    for r in robots {
        for (led, y, a) in leds(r) {
            let c = if led.a == 0 { palette::LED_OFF } else { led };
            out.disc(at(r, 0.62, y), 0.14 * radius, c.fade(a));
        }
    }
    let side = scene.marker_side_m;
    let q = side * 4.0 / 6.0;
    let mut unknown = 0;
    let coded: Vec<(&RobotState, u16)> = robots
        .iter()
        .filter_map(|r| {
            let code = marker_code(r.marker_id?).ok();
            unknown += u32::from(code.is_none());
            Some((*r, code?))
        })
        .collect();
    for (r, _) in &coded {
        out.rect(
            centre(r),
            r.pose.theta_rad,
            [q, q],
            0.1 * q,
            Color::WHITE.fade(alpha(r)),
        );
    }
    for (r, code) in &coded {
        let a = if r.kind == RobotKind::Virtual {
            0.6
        } else {
            1.0
        };
        out.marker(centre(r), marker_up_rad(r.pose.theta_rad), side, *code, a);
    }
    unknown
}
