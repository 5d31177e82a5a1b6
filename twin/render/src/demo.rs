//! Synthetic runs for tests, benchmarks and demos: robots on circles around the arena with
//! blinking LEDs, barrier and contact flags.

use crate::scene::{Color, FrameState, Pose2, RobotKind, RobotState};
use crate::trails::TrailRecorder;

/// `n_frames` frames, `step_s` apart, of `n_robots` robots (ids and markers 0..n) driving
/// on circles; every fifth robot is virtual. Deterministic.
#[must_use]
pub fn circling_robots(n_robots: u32, n_frames: u32, step_s: f64) -> Vec<FrameState> {
    let mut trails = TrailRecorder::new(120, 0.01);
    (0..n_frames)
        .map(|k| {
            let t = f64::from(k) * step_s;
            let mut frame = FrameState {
                time_s: t,
                robots: (0..n_robots).map(|i| robot_at(i, n_robots, t)).collect(),
            };
            trails.record(&mut frame);
            frame
        })
        .collect()
}

fn robot_at(i: u32, n: u32, t: f64) -> RobotState {
    let cols = n.clamp(1, 5);
    let (col, row) = (f64::from(i % cols), f64::from(i / cols));
    let rows = f64::from(n.div_ceil(cols).max(1));
    let centre = [
        -1.2 + 2.4 * (col + 0.5) / f64::from(cols),
        -0.75 + 1.5 * (row + 0.5) / rows,
    ];
    let radius_m = 0.12 + 0.02 * f64::from(i % 3);
    let omega = (0.8 + 0.1 * f64::from(i % 4)) * if i.is_multiple_of(2) { 1.0 } else { -1.0 };
    let phase = f64::from(i) * 0.7 + omega * t;
    let heading = phase + omega.signum() * std::f64::consts::FRAC_PI_2;
    let mut r = RobotState::new(
        i,
        Pose2::new(
            centre[0] + radius_m * phase.cos(),
            centre[1] + radius_m * phase.sin(),
            heading,
        ),
    );
    let blink = ((t * 2.0) as u32 + i).is_multiple_of(2);
    r.leds = [
        if blink {
            Color::rgb(0, 220, 60)
        } else {
            Color::OFF
        },
        Color::rgb(255, 40, 40),
    ];
    r.kind = if i % 5 == 4 {
        RobotKind::Virtual
    } else {
        RobotKind::Physical
    };
    r.barrier_active = (phase.sin() > 0.8) && i.is_multiple_of(3);
    r.in_contact = (phase.cos() > 0.95) && i % 4 == 1;
    if r.in_contact {
        r.contact_points_m = vec![r.pose.world_from_robot([0.055, 0.0])];
    }
    r
}
