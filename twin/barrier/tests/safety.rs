//! Safety by simulation: robots driven to goals through each other,
//! integrated with the twin's Euler step (dt = 1/30 s) under the filter,
//! never come closer than the safety distance (minus a small tolerance),
//! never cross a wall margin and never enter an obstacle's clearance.
//! Both profiles, both modes, both dynamics, 2 to 50 robots.

mod common;

use proptest::prelude::*;
use twin_barrier::{BarrierConfig, Boundary, Dynamics, Mode, Obstacle, Profile, SafetyFilter};
use twin_control::mapping::{projection_point, uni_to_si};

const STEPS: usize = 300;

/// Single integrators: the rows hold to ~1e-11 m/s and the Euler step is
/// exact for them, so only rounding remains.
const SI_TOL_M: f64 = 1e-6;
/// Unicycles: the projection point does not move exactly as `dt u` over an
/// Euler step (the heading turns by `dt omega`), off by up to about
/// `dt^2 |u|^2 / (2 d)`, 0.4 mm at the rps defaults.
const UNI_TOL_M: f64 = 2e-3;

fn run(
    profile: Profile,
    mode: Mode,
    unicycle: bool,
    seed: u64,
    n: usize,
    obstacle: bool,
) -> Result<(), TestCaseError> {
    let mut b = BarrierConfig::builder(profile).mode(mode);
    if unicycle {
        b = b.unicycle();
    }
    // Defaults depend on whether walls are set (rps unicycles): probe with walls.
    let probe = b
        .clone()
        .boundary(Boundary::from_array([-9.0, 9.0, -9.0, 9.0]))
        .build()
        .unwrap();
    let ds = probe.si_safety_distance_m();
    let d = match probe.dynamics() {
        Dynamics::SingleIntegrator => 0.0,
        Dynamics::Unicycle {
            projection_distance_m,
        } => projection_distance_m,
    };
    let mut scene = common::random_scene(seed, n, 1.05 * ds, ds, d);
    let h = scene.half_m;
    b = b.boundary(Boundary::from_array([-h, h, -h, h]));
    let obstacle_r = 0.04;
    let clearance = match profile {
        Profile::Paper => 0.5 * ds,
        Profile::Rps => ds,
    } + obstacle_r;
    if obstacle {
        b = b.obstacle(Obstacle::Point {
            centre_m: [0.0, 0.0],
            radius_m: obstacle_r,
        });
        let keep = |p: &[f64; 3]| {
            let q = projection_point(*p, d);
            q[0].hypot(q[1]) > clearance * 1.05
        };
        let kept: Vec<usize> = (0..scene.poses.len())
            .filter(|&i| keep(&scene.poses[i]))
            .collect();
        scene.poses = kept.iter().map(|&i| scene.poses[i]).collect();
        scene.goals = kept.iter().map(|&i| scene.goals[i]).collect();
    }
    let cfg = b.build().unwrap();
    assert_eq!(cfg.si_safety_distance_m(), ds);
    let tol = if unicycle { UNI_TOL_M } else { SI_TOL_M };
    let mut filter = SafetyFilter::new(cfg.clone());
    let mut worst_gap_m = f64::INFINITY;
    let mut braked = 0;
    for step in 0..STEPS {
        let u_hat = common::nominal(&cfg, &scene, 0.9 * cfg.speed_limit_mps());
        let out = filter.filter(&scene.poses, &u_hat).unwrap();
        prop_assert!(out.commands.iter().flatten().all(|v| v.is_finite()));
        // Braking (an infeasible QP) only happens once something is
        // already violated, which only the unicycles' Euler error can do.
        let violated = out.stats.pairs_inside_safety_distance + out.stats.margins_violated;
        prop_assert!(
            out.stats.braked_robots == 0 || (unicycle && violated > 0),
            "step {step}: {:?}",
            out.stats
        );
        braked += out.stats.braked_robots;
        let cmds = out.commands.clone();
        let out = out.clone();
        if mode == Mode::Decentralized {
            // The halves add up: every full pair row holds for the outputs.
            let p: Vec<[f64; 2]> = scene
                .poses
                .iter()
                .map(|q| projection_point(*q, d))
                .collect();
            let u: Vec<[f64; 2]> = match cfg.dynamics() {
                Dynamics::SingleIntegrator => cmds.clone(),
                Dynamics::Unicycle { .. } => scene
                    .poses
                    .iter()
                    .zip(&cmds)
                    .map(|(q, c)| uni_to_si(*c, *q, d))
                    .collect(),
            };
            for i in 0..p.len() {
                for j in i + 1..p.len() {
                    let e = [p[i][0] - p[j][0], p[i][1] - p[j][1]];
                    let hh = e[0] * e[0] + e[1] * e[1] - ds * ds;
                    let rate = match profile {
                        Profile::Paper => cfg.gain() * hh,
                        Profile::Rps => cfg.gain() * hh * hh * hh,
                    };
                    let lhs = -2.0 * (e[0] * (u[i][0] - u[j][0]) + e[1] * (u[i][1] - u[j][1]));
                    // A braked robot (u = 0) gives no share: the other's half
                    // still keeps h from falling.
                    let bound = match (out.braked[i].is_some(), out.braked[j].is_some()) {
                        (false, false) => rate,
                        (true, true) => 0.0,
                        _ => rate.max(0.5 * rate),
                    };
                    prop_assert!(
                        lhs <= bound + 1e-8,
                        "pair row ({i}, {j}) violated by {:e}",
                        lhs - rate
                    );
                }
            }
        }
        common::integrate(cfg.dynamics(), &mut scene.poses, &cmds);
        let (point, _centre) = common::min_distances(&cfg, &scene.poses);
        worst_gap_m = worst_gap_m.min(point - ds);
        prop_assert!(
            point >= ds - tol,
            "step {step}: pair at {point} < {ds} - {tol}"
        );
        for q in &scene.poses {
            let p = projection_point(*q, d);
            let margin = h - 0.5 * ds - p[0].abs().max(p[1].abs());
            prop_assert!(margin >= -tol, "step {step}: wall margin {margin}");
            if obstacle {
                prop_assert!(
                    p[0].hypot(p[1]) >= clearance - tol,
                    "step {step}: in the obstacle's clearance"
                );
            }
        }
    }
    eprintln!(
        "{profile:?} {mode:?} unicycle={unicycle} n={n}: closest approach D + {worst_gap_m:.2e} m, {braked} robot-steps braked"
    );
    Ok(())
}

macro_rules! safety_test {
    ($name:ident, $profile:expr, $mode:expr, $unicycle:expr) => {
        proptest! {
            #![proptest_config(ProptestConfig { cases: 3, failure_persistence: None, ..ProptestConfig::default() })]
            #[test]
            fn $name(seed in any::<u64>(), n in 2usize..=50, obstacle in any::<bool>()) {
                run($profile, $mode, $unicycle, seed, n, obstacle)?;
            }
        }
    };
}

safety_test!(
    paper_centralized_single_integrator,
    Profile::Paper,
    Mode::Centralized,
    false
);
safety_test!(
    paper_centralized_unicycle,
    Profile::Paper,
    Mode::Centralized,
    true
);
safety_test!(
    paper_decentralized_single_integrator,
    Profile::Paper,
    Mode::Decentralized,
    false
);
safety_test!(
    paper_decentralized_unicycle,
    Profile::Paper,
    Mode::Decentralized,
    true
);
safety_test!(
    rps_centralized_single_integrator,
    Profile::Rps,
    Mode::Centralized,
    false
);
safety_test!(
    rps_centralized_unicycle,
    Profile::Rps,
    Mode::Centralized,
    true
);
safety_test!(
    rps_decentralized_single_integrator,
    Profile::Rps,
    Mode::Decentralized,
    false
);
safety_test!(
    rps_decentralized_unicycle,
    Profile::Rps,
    Mode::Decentralized,
    true
);
