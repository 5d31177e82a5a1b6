use std::f64::consts::{FRAC_PI_2, PI};

use super::*;

fn checker() -> Checker {
    Checker::new(CheckSettings {
        boundary: [-1.6, 1.6, -1.0, 1.0],
        too_close_m: 0.135,
        offset_m: 0.025,
    })
}

#[test]
fn hand_built_trajectory_counts() {
    let mut c = checker();
    // Step 0: all fine. Two robots 0.3 m apart facing away.
    assert_eq!(
        c.check_step(&[[0.0, 0.0, 0.0], [-0.3, 0.0, 0.0]], &[false, false]),
        StepViolations::default()
    );
    // Step 1: robot 1 outside (x < -1.6), and an actuator limit.
    let v = c.check_step(&[[0.0, 0.0, 0.0], [-1.61, 0.0, 0.0]], &[false, true]);
    assert!(v.outside_boundaries && v.actuator_limit && !v.too_close);
    // Step 2: centres 0.16 m apart but facing each other: offset points
    // 0.11 m apart, too close.
    let v = c.check_step(&[[0.0, 0.0, PI], [-0.16, 0.0, 0.0]], &[false, false]);
    assert!(v.too_close && !v.outside_boundaries);
    // Step 3: the same centres facing away: offset points 0.21 m apart.
    let v = c.check_step(&[[0.0, 0.0, 0.0], [-0.16, 0.0, PI]], &[false, false]);
    assert!(!v.too_close);
    // Step 4: exactly 0.135 apart counts (inclusive, as `<=`).
    let v = c.check_step(
        &[[0.135, 0.0, -FRAC_PI_2], [0.0, 0.0, -FRAC_PI_2]],
        &[false, false],
    );
    assert!(v.too_close);
    assert_eq!(
        c.counts(),
        CheckCounts {
            iterations: 5,
            steps: 5,
            outside_boundaries_steps: 1,
            too_close_steps: 2,
            too_close_pairs: 2,
            actuator_limit_steps: 1,
            outside_boundaries_robot_max: 1,
            too_close_robot_max: 2,
        }
    );
    let verdict = c.counts().verdict(ApiGeneration::V2, 0.033);
    assert!(!verdict.passed);
    assert_eq!(verdict.errors.len(), 2);
    // V2 prints no warnings next to hard errors.
    assert!(verdict.warnings.is_empty());
}

/// Three robots in a row 0.1 m apart, all facing up: pairs (0,1) and (1,2)
/// are too close (0.1 <= 0.135), (0,2) is not (0.2). Held for 3 steps:
/// V2 counts 2 pairs per step = 6; v1 counts robot 1 in 2 collisions per
/// step = 6 for robot 1, 3 for robots 0 and 2, and reports the maximum 6.
/// Robot 2 is outside in the second step (x = 1.7), robot 0 in the third (x = -1.65).
#[test]
fn pair_and_robot_counts_of_the_two_generations() {
    let mut c = checker();
    let row = [
        [0.0, 0.0, FRAC_PI_2],
        [0.1, 0.0, FRAC_PI_2],
        [0.2, 0.0, FRAC_PI_2],
    ];
    c.check_step(&row, &[false; 3]);
    // Robot 2's centre at 1.7 (outside) and the row shifted: the same gaps.
    let shifted = [
        [1.5, 0.0, FRAC_PI_2],
        [1.6, 0.0, FRAC_PI_2],
        [1.7, 0.0, FRAC_PI_2],
    ];
    c.check_step(&shifted, &[false; 3]);
    let shifted2 = [
        [-1.65, 0.0, FRAC_PI_2],
        [-1.55, 0.0, FRAC_PI_2],
        [-1.45, 0.0, FRAC_PI_2],
    ];
    c.check_step(&shifted2, &[false; 3]);
    let k = c.counts();
    assert_eq!(k.too_close_pairs, 6);
    assert_eq!(k.too_close_steps, 3);
    assert_eq!(k.too_close_robot_max, 6);
    assert_eq!(k.outside_boundaries_steps, 2);
    // Robot 2 outside once (x = 1.7), robot 0 once (x = -1.65).
    assert_eq!(k.outside_boundaries_robot_max, 1);
    assert_eq!(k.error_counts(ApiGeneration::V2), (2, 6));
    assert_eq!(k.error_counts(ApiGeneration::V1), (1, 6));
}

#[test]
fn unchecked_steps_count_as_iterations_only() {
    let mut c = checker();
    c.skip_step();
    c.skip_step();
    c.check_step(&[[0.0, 0.0, 0.0]], &[true]);
    let k = c.counts();
    assert_eq!((k.iterations, k.steps, k.actuator_limit_steps), (3, 1, 1));
}

/// The texts of V2's `debug()`, character for character.
#[test]
fn v2_texts_verbatim() {
    let clean = CheckCounts {
        iterations: 4373,
        steps: 3000,
        ..CheckCounts::default()
    };
    assert_eq!(
        clean.verdict(ApiGeneration::V2, 0.033).text,
        "Your simulation took approximately 144.31 real seconds to execute.\n\n\
         No errors or warnings in your simulation!  Your script will run on the Robotarium!\n\n"
    );
    let warn = CheckCounts {
        actuator_limit_steps: 71,
        ..clean
    };
    let v = warn.verdict(ApiGeneration::V2, 0.033);
    assert!(v.passed);
    assert_eq!(
        v.text,
        "Your simulation took approximately 144.31 real seconds to execute.\n\n\
         No hard errors detected, your script will run on the Robotarium!\n\n\
         WARNING: 71 out of 4373 (~2%) timesteps had velocity command(s) exceed actuator limits.\n\
         \x20        A large percentage of exceeded actuator commands will cause noticeable\n\
         \x20        differences between this simulation and the physical Robotarium.\n"
    );
    let bad = CheckCounts {
        iterations: 100,
        steps: 100,
        too_close_pairs: 7,
        outside_boundaries_steps: 3,
        actuator_limit_steps: 5,
        ..CheckCounts::default()
    };
    let v = bad.verdict(ApiGeneration::V2, 0.033);
    assert!(!v.passed);
    assert_eq!(
        v.text,
        "Your simulation took approximately 3.30 real seconds to execute.\n\n\
         Errors detected, your script will NOT run on the Robotarium!\n\n\
         Errors:\n\
         \t Simulation had 7 time steps where robots were too close (potential collision).\n\
         \t Simulation had 3 time steps where robots were outside boundaries.\n\
         \nPlease fix the noted errors in your simulation; otherwise, your experiment will be rejected.\n"
    );
}

/// The text of v1's `call_at_scripts_end()`, character for character.
#[test]
fn v1_texts_verbatim() {
    // 3000 * 0.033 is 99.0 in floating point (v1 rounds up with ceil).
    let clean = CheckCounts {
        iterations: 3000,
        steps: 3000,
        ..CheckCounts::default()
    };
    let v = clean.verdict(ApiGeneration::V1, 0.033);
    assert_eq!(
        v.text,
        "##### DEBUG OUTPUT #####\n\
         Your simulation will take approximately 99 real seconds when deployed on the Robotarium. \n\n\
         No errors in your simulation! Acceptance of your experiment is likely!\n"
    );
    let bad = CheckCounts {
        iterations: 30,
        steps: 30,
        outside_boundaries_robot_max: 4,
        too_close_robot_max: 9,
        actuator_limit_steps: 2,
        ..CheckCounts::default()
    };
    let v = bad.verdict(ApiGeneration::V1, 0.033);
    assert!(!v.passed);
    assert_eq!(
        v.text,
        "##### DEBUG OUTPUT #####\n\
         Your simulation will take approximately 1 real seconds when deployed on the Robotarium. \n\n\
         \t Simulation had 4 iteration(s) robots were outside the boundaries.\n\n\
         \t Simulation had 9 iteration(s) where robots collided.\n\n\
         \t Simulation had 2 iteration(s) where the actuator limits of at least one robot were exceeded and thresholded to their maximum rotational velocity.\n"
    );
}

#[test]
fn clean_run_passes() {
    let mut c = checker();
    for _ in 0..10 {
        c.check_step(&[[0.0, 0.0, 0.0], [1.0, 0.5, 1.0]], &[false, false]);
    }
    let v = c.counts().verdict(ApiGeneration::V1, 1.0 / 30.0);
    assert!(v.passed && v.warnings.is_empty());
}
