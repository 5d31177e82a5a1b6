//! The crossing crowd through the interior-point path: a jam of 64 robots
//! (one cluster, past the interior-point threshold) filtered step by step
//! on the same inputs with the default solvers, with the exact active-set
//! method alone and with clarabel alone. The commands equal the active
//! set's within 1e-8 m/s and clarabel's within 1e-5 m/s (clarabel's answer
//! is exact only where its polishing settles; elsewhere it is off by up to
//! about 1e-5), the statuses agree, and the interior-point method solved
//! the jam.

use twin_barrier::bench::{CrossingCrowd, TwinRobot};
use twin_barrier::{Mode, Profile, SafetyFilter};

const DT_S: f64 = 1.0 / 30.0;

fn run(profile: Profile) {
    let crowd = CrossingCrowd::new(64, 0.3, 1.0);
    let config = |active_set: bool, interior_point: bool| {
        TwinRobot::GRITSBOT_X
            .filter_config(profile, Mode::Centralized, crowd.boundary)
            .active_set(active_set)
            .interior_point(interior_point)
            .build()
            .unwrap()
    };
    let mut mine = SafetyFilter::new(config(true, true));
    let mut exact = SafetyFilter::new(config(true, false));
    let mut theirs = SafetyFilter::new(config(false, false));
    let mut worst_exact = 0.0f64;
    let mut poses = crowd.poses.clone();
    let (mut interior, mut worst) = (0, 0.0f64);
    for _ in 0..150 {
        // Drive straight at the goal through the projection point: a
        // single-integrator velocity mapped to [v, omega].
        let commands: Vec<[f64; 2]> = poses
            .iter()
            .zip(&crowd.goals)
            .map(|(p, g)| {
                let (dx, dy) = (g[0] - p[0], g[1] - p[1]);
                let d = dx.hypot(dy).max(1e-9);
                let (ux, uy) = (0.15 * dx / d, 0.15 * dy / d);
                let (s, c) = p[2].sin_cos();
                [c * ux + s * uy, (-s * ux + c * uy) / 0.05]
            })
            .collect();
        let a = mine.filter(&poses, &commands).unwrap().clone();
        let e = exact.filter(&poses, &commands).unwrap();
        let gap = |x: &[f64; 2], y: &[f64; 2]| (x[0] - y[0]).hypot(0.05 * (x[1] - y[1]));
        for (p, q) in a.commands.iter().zip(&e.commands) {
            worst_exact = worst_exact.max(gap(p, q));
        }
        assert_eq!(a.status, e.status);
        let b = theirs.filter(&poses, &commands).unwrap();
        interior += a.stats.interior_point_solves;
        for (p, q) in a.commands.iter().zip(&b.commands) {
            worst = worst.max(gap(p, q));
        }
        assert_eq!(a.status, b.status);
        for (p, u) in poses.iter_mut().zip(&a.commands) {
            let (s, c) = p[2].sin_cos();
            p[0] += DT_S * u[0] * c;
            p[1] += DT_S * u[0] * s;
            p[2] += DT_S * u[1];
        }
    }
    assert!(
        worst_exact <= 1e-8,
        "{profile:?}: max |d cmd| from the active set = {worst_exact:e}"
    );
    assert!(
        worst <= 1e-5,
        "{profile:?}: max |d cmd| from clarabel = {worst:e}"
    );
    assert!(
        interior >= 20,
        "{profile:?}: only {interior} interior-point solves"
    );
}

#[test]
fn rps_jam_agrees_with_clarabel() {
    run(Profile::Rps);
}

#[test]
fn paper_jam_agrees_with_clarabel() {
    run(Profile::Paper);
}
