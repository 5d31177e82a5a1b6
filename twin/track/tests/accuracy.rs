//! Accuracy on rendered frames with known truth: the testbed's camera (published
//! intrinsics and distortion, 3 m above the arena centre, markers about 12 px), 20 robots
//! 6 cm tall at random poses with four in the arena's corners. Every marker must be found;
//! mean position error at most 2 mm and mean heading error at most 1 degree, clean, with
//! pixel noise, and with mild blur. Run with `--nocapture` to see the figures.

mod common;

use common::{Errors, add_noise, blur, run_accuracy};

const FRAMES: u32 = 10;
const ROBOTS: u32 = 20;

fn check(errors: &Errors, label: &str, max_position_m: f64, max_heading_deg: f64) {
    println!("{}", errors.report(label));
    assert_eq!(
        errors.found, errors.expected,
        "{label}: every marker is found"
    );
    let pos = Errors::mean(&errors.position_m);
    let head = Errors::mean(&errors.heading_rad).to_degrees();
    assert!(pos <= 2e-3, "{label}: mean position error {pos} m");
    assert!(head <= 1.0, "{label}: mean heading error {head} deg");
    // No single robot far off either.
    assert!(
        Errors::max(&errors.position_m) <= max_position_m,
        "{label}: worst position"
    );
    assert!(
        Errors::max(&errors.heading_rad).to_degrees() <= max_heading_deg,
        "{label}: worst heading"
    );
}

#[test]
fn clean_frames_two_millimetres_one_degree() {
    let errors = run_accuracy(FRAMES, ROBOTS, 1000, |_, _| {});
    check(&errors, "clean", 2e-3, 1.0);
}

#[test]
fn noisy_frames_two_millimetres_one_degree() {
    // Gaussian noise, 4 code values (a webcam in good light).
    let errors = run_accuracy(FRAMES, ROBOTS, 2000, |f, seed| add_noise(f, 4.0, seed));
    check(&errors, "noise 4/255", 4e-3, 3.0);
}

#[test]
fn blurred_frames_two_millimetres_one_degree() {
    // Gaussian blur of 0.7 px (slight defocus), then noise of 2 code values.
    let errors = run_accuracy(FRAMES, ROBOTS, 3000, |f, seed| {
        blur(f, 0.7);
        add_noise(f, 2.0, seed);
    });
    check(&errors, "blur 0.7 px + noise 2/255", 4e-3, 3.0);
}
