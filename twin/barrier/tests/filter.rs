//! Tiny hand-solved problems and the edge cases: no robots, one robot,
//! coincident robots, robots inside the safety distance, non-finite input.

use twin_barrier::{
    BarrierConfig, Boundary, BrakeReason, ConstraintKind, DriveLimits, FilterStatus, InputError,
    Mode, Obstacle, Profile, SafetyFilter, Wall,
};

fn paper(mode: Mode) -> SafetyFilter {
    let cfg = BarrierConfig::builder(Profile::Paper)
        .mode(mode)
        .speed_limit_mps(1.0)
        .build()
        .unwrap();
    SafetyFilter::new(cfg)
}

const MODES: [Mode; 2] = [Mode::Centralized, Mode::Decentralized];

#[test]
fn far_apart_robots_keep_their_commands_bit_for_bit() {
    for profile in [Profile::Paper, Profile::Rps] {
        for mode in MODES {
            for unicycle in [false, true] {
                let b = BarrierConfig::builder(profile).mode(mode);
                let cfg = if unicycle { b.unicycle() } else { b }.build().unwrap();
                let mut f = SafetyFilter::new(cfg);
                let poses: Vec<[f64; 3]> = (0..20)
                    .map(|i| [i as f64 * 2.0, (i % 3) as f64, 0.1 * i as f64])
                    .collect();
                let cmds: Vec<[f64; 2]> = (0..20)
                    .map(|i| [0.01 * (i as f64).sin(), 0.013 * (i as f64).cos()])
                    .collect();
                let out = f.filter(&poses, &cmds).unwrap();
                assert_eq!(
                    out.commands, cmds,
                    "{profile:?} {mode:?} unicycle={unicycle}"
                );
                assert!(out.modified.iter().all(|m| !m));
                assert!(out.deviation_mps.iter().all(|&d| d == 0.0));
                assert_eq!(out.status, FilterStatus::Solved);
                assert_eq!((out.stats.clarabel_solves, out.stats.planar_solves), (0, 0));
                assert!(out.active.is_empty());
            }
        }
    }
}

#[test]
fn head_on_pair_is_slowed_symmetrically() {
    // e = x0 - x1 = (-0.2, 0), h = 0.04 - 0.0064: 0.4 (u0x - u1x) <= 10 h, so
    // u0x - u1x <= 0.84 and by symmetry u0x = 0.42 (decentralized: each
    // robot's half row 0.4 u0x <= 5 h gives the same).
    for mode in MODES {
        let mut f = paper(mode);
        let out = f
            .filter_positions(&[[-0.1, 0.0], [0.1, 0.0]], &[[0.5, 0.0], [-0.5, 0.0]])
            .unwrap();
        let c = &out.commands;
        assert!(
            (c[0][0] - 0.42).abs() < 1e-7 && (c[1][0] + 0.42).abs() < 1e-7,
            "{mode:?} {c:?}"
        );
        assert!(c[0][1].abs() < 1e-7 && c[1][1].abs() < 1e-7);
        assert_eq!(out.modified, vec![true, true]);
        assert!((out.deviation_mps[0] - 0.08).abs() < 1e-7);
        assert_eq!(out.active[0].kind, ConstraintKind::Pair { i: 0, j: 1 });
    }
}

#[test]
fn tallies_add_up_per_robot() {
    let mut f = paper(Mode::Centralized);
    let x = [[-0.1, 0.0], [0.1, 0.0], [3.0, 0.0]];
    let u = [[0.5, 0.0], [-0.5, 0.0], [0.1, 0.0]];
    for _ in 0..2 {
        f.filter_positions(&x, &u).unwrap();
    }
    let t = f.tallies();
    assert_eq!(
        (t[0].steps, t[0].modified_steps, t[2].modified_steps),
        (2, 2, 0)
    );
    assert!((t[1].deviation_max_mps - 0.08).abs() < 1e-7);
    assert!((t[1].mean_deviation_mps() - 0.08).abs() < 1e-7);
    assert_eq!(f.counters().modified_robot_steps, 4);
}

#[test]
fn wall_and_speed_rows_hand_solved() {
    // Paper wall row: u_x <= 10 (1 - 0.04 - 0.5) = 4.6; box bound 10 m/s.
    let cfg = BarrierConfig::builder(Profile::Paper)
        .speed_limit_mps(10.0)
        .boundary(Boundary::from_array([-1.0, 1.0, -1.0, 1.0]))
        .build()
        .unwrap();
    let mut f = SafetyFilter::new(cfg);
    let out = f.filter_positions(&[[0.5, 0.0]], &[[8.0, 1.0]]).unwrap();
    assert!((out.commands[0][0] - 4.6).abs() < 1e-9 && (out.commands[0][1] - 1.0).abs() < 1e-9);
    assert_eq!(
        out.active[0].kind,
        ConstraintKind::Boundary {
            robot: 0,
            wall: Wall::XMax
        }
    );
    // Paper box: (0.3, 0.05) -> (0.1, 0.05).
    let mut f = SafetyFilter::new(BarrierConfig::builder(Profile::Paper).build().unwrap());
    let out = f.filter_positions(&[[0.0, 0.0]], &[[0.3, 0.05]]).unwrap();
    assert!((out.commands[0][0] - 0.1).abs() < 1e-12 && (out.commands[0][1] - 0.05).abs() < 1e-12);
    // rps octagon: (1, 0) -> (0.2 cos(pi/8), 0).
    let mut f = SafetyFilter::new(BarrierConfig::builder(Profile::Rps).build().unwrap());
    let out = f.filter_positions(&[[0.0, 0.0]], &[[1.0, 0.0]]).unwrap();
    let face = 0.2 * (std::f64::consts::PI / 8.0).cos();
    assert!((out.commands[0][0] - face).abs() < 1e-12 && out.commands[0][1].abs() < 1e-12);
    assert_eq!(out.active[0].kind, ConstraintKind::Speed { robot: 0 });
}

#[test]
fn no_robots_and_one_robot() {
    for mode in MODES {
        let mut f = paper(mode);
        let out = f.filter(&[], &[]).unwrap();
        assert!(out.commands.is_empty() && out.status == FilterStatus::Solved);
        let out = f.filter(&[[0.0, 0.0, 0.0]], &[[0.2, -0.1]]).unwrap();
        assert_eq!(out.commands, vec![[0.2, -0.1]]);
    }
}

#[test]
fn coincident_robots_brake_and_are_counted() {
    for mode in MODES {
        let mut f = paper(mode);
        let out = f
            .filter_positions(&[[0.3, 0.3], [0.3, 0.3], [5.0, 5.0]], &[[0.1, 0.0]; 3])
            .unwrap();
        assert_eq!(out.commands[..2], [[0.0; 2]; 2]);
        assert_eq!(out.braked[..2], [Some(BrakeReason::Infeasible); 2]);
        assert_eq!(out.commands[2], [0.1, 0.0], "the far robot is not affected");
        assert_eq!(out.status, FilterStatus::Infeasible);
        assert_eq!(f.counters().braked_robot_steps, 2);
        assert!(f.counters().infeasible_problems >= 1);
    }
}

#[test]
fn robots_inside_the_safety_distance_are_pushed_apart() {
    // 6 cm apart with D_s = 8 cm, driving into each other: the rows ask for
    // separation at rate -gamma h > 0, so the gap grows.
    for mode in MODES {
        let mut f = paper(mode);
        let x = [[-0.03, 0.0], [0.03, 0.0]];
        let out = f.filter_positions(&x, &[[0.2, 0.0], [-0.2, 0.0]]).unwrap();
        let gap_rate = out.commands[1][0] - out.commands[0][0];
        assert!(gap_rate > 0.0, "{mode:?}: {:?}", out.commands);
        assert_eq!(out.stats.pairs_inside_safety_distance, 1);
        assert_eq!(out.status, FilterStatus::Solved);
    }
}

#[test]
fn non_finite_input_brakes_only_that_robot() {
    for mode in MODES {
        let mut f = paper(mode);
        // Robot 1 drives at robot 0, whose command is NaN: 0 stops, 1 avoids it.
        let x = [[0.0, 0.0], [0.2, 0.0], [3.0, 0.0], [f64::NAN, 0.0]];
        let u = [[f64::NAN, 0.0], [-1.0, 0.0], [0.1, 0.1], [0.1, 0.0]];
        let out = f.filter_positions(&x, &u).unwrap();
        assert_eq!(out.commands[0], [0.0; 2]);
        assert_eq!(out.braked[0], Some(BrakeReason::NonFiniteCommand));
        assert_eq!(out.braked[3], Some(BrakeReason::NonFiniteState));
        assert_eq!(out.commands[3], [0.0; 2]);
        // Against a robot fixed at zero: -u1x <= 10 h / 0.4 = 0.84 (the full
        // row centralized, half of it decentralized).
        let limit = if mode == Mode::Centralized {
            -0.84
        } else {
            -0.42
        };
        assert!(
            (out.commands[1][0] - limit).abs() < 1e-7,
            "{mode:?} {:?}",
            out.commands
        );
        assert_eq!(out.commands[2], [0.1, 0.1]);
        assert_eq!(out.status, FilterStatus::NonFiniteInput);
        assert!(out.commands.iter().flatten().all(|v| v.is_finite()));
        assert_eq!(
            (
                f.counters().non_finite_commands,
                f.counters().non_finite_states
            ),
            (1, 1)
        );
    }
}

#[test]
fn huge_commands_come_out_bounded() {
    for profile in [Profile::Paper, Profile::Rps] {
        for mode in MODES {
            let cfg = BarrierConfig::builder(profile).mode(mode).build().unwrap();
            let alpha = cfg.max_speed_norm_mps();
            let mut f = SafetyFilter::new(cfg);
            let x = [[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]];
            let u = [[1e12, -1e12], [-1e300, 0.0], [0.0, f64::MAX]];
            let out = f.filter_positions(&x, &u).unwrap();
            for c in &out.commands {
                assert!(
                    c[0].hypot(c[1]) <= alpha + 1e-6,
                    "{profile:?} {mode:?} {c:?}"
                );
            }
        }
    }
}

#[test]
fn mis_sized_input_is_an_error() {
    let mut f = paper(Mode::Centralized);
    let err = f.filter(&[[0.0; 3]], &[]).unwrap_err();
    assert_eq!(
        err,
        InputError::LengthMismatch {
            states: 1,
            commands: 0
        }
    );
    let cfg = BarrierConfig::builder(Profile::Rps)
        .unicycle()
        .build()
        .unwrap();
    let mut f = SafetyFilter::new(cfg);
    assert_eq!(
        f.filter_positions(&[[0.0; 2]], &[[0.0; 2]]).unwrap_err(),
        InputError::HeadingsRequired
    );
}

#[test]
fn drive_limits_hold_for_unicycles() {
    let limits = DriveLimits::RPS_V2;
    for mode in MODES {
        let cfg = BarrierConfig::builder(Profile::Rps)
            .unicycle()
            .mode(mode)
            .drive_limits(limits)
            .build()
            .unwrap();
        let mut f = SafetyFilter::new(cfg);
        let poses: Vec<[f64; 3]> = (0..12).map(|k| [k as f64, 0.0, 0.5 * k as f64]).collect();
        let cmds: Vec<[f64; 2]> = (0..12)
            .map(|k| [0.2 * (k as f64).cos(), 4.0 * (k as f64).sin()])
            .collect();
        let out = f.filter(&poses, &cmds).unwrap();
        for c in &out.commands {
            let w = 0.5 * limits.base_length_m * c[1];
            assert!(
                (c[0] + w).abs() <= 0.2 + 1e-7 && (c[0] - w).abs() <= 0.2 + 1e-7,
                "{c:?}"
            );
        }
    }
}

#[test]
fn point_obstacle_row_hand_solved() {
    // Paper, clearance D/2 = 0.04 plus radius 0.06 = 0.1 from the centre at
    // (0.2, 0): 0.4 u_x <= 10 (0.04 - 0.01), so u_x <= 0.75.
    let cfg = BarrierConfig::builder(Profile::Paper)
        .speed_limit_mps(1.0)
        .obstacle(Obstacle::Point {
            centre_m: [0.2, 0.0],
            radius_m: 0.06,
        })
        .build()
        .unwrap();
    let mut f = SafetyFilter::new(cfg);
    let out = f.filter_positions(&[[0.0, 0.0]], &[[0.9, 0.0]]).unwrap();
    assert!(
        (out.commands[0][0] - 0.75).abs() < 1e-9,
        "{:?}",
        out.commands
    );
    assert_eq!(
        out.active[0].kind,
        ConstraintKind::Obstacle {
            robot: 0,
            obstacle: 0
        }
    );
}
