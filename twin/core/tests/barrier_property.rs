//! With barriers on, random scenes of 2 to 50 robots driving to goals
//! through each other never bring two robots closer than the safety
//! distance, and the twin's damage stays zero: both profiles, both modes,
//! through the full pipeline (noise, gap, wheel limits, rapier contacts).

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{SafetyStatus, Twin};
use twin_core::scene::Scene;

/// `n` robots at random starts; each drives to another robot's start (a
/// random permutation), so paths cross.
///
/// The filter certifies the projection points (d = 0.05 m ahead) at
/// D_s + 2d = 0.25 m, so every start must already be in that safe set. With
/// any headings that takes centres D_s + 4d = 0.35 m apart, and 50 robots do
/// not fit the arena at that spacing; so starts are random cells of a
/// 10 x 6 grid with 0.30 m pitch, jittered by up to 5 mm per axis (centres
/// at least 0.29 m apart), and headings spread +-0.3 rad around a random
/// common heading: projection points at least 0.29 - 2d sin 0.3 = 0.26 m
/// apart.
fn scene(
    n: usize,
    seed: u64,
    profile: &str,
    mode: &str,
    noise: bool,
    gap: bool,
    ds: f64,
) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cells: Vec<(usize, usize)> =
        (0..10).flat_map(|c| (0..6).map(move |r| (c, r))).collect();
    for i in (1..cells.len()).rev() {
        cells.swap(i, rng.random_range(0..=i));
    }
    let heading: f64 = rng.random_range(-2.8..2.8);
    let starts: Vec<[f64; 3]> = cells[..n]
        .iter()
        .map(|&(c, r)| {
            [
                -1.35 + 0.3 * c as f64 + rng.random_range(-0.005..0.005),
                -0.75 + 0.3 * r as f64 + rng.random_range(-0.005..0.005),
                heading + rng.random_range(-0.3..0.3),
            ]
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let robots: String = starts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            format!(
                "[[robots]]\nid = {i}\npose = [{}, {}, {}]\n",
                p[0], p[1], p[2]
            )
        })
        .collect();
    let goals: Vec<String> = order
        .iter()
        .map(|&k| format!("[{}, {}]", starts[k][0], starts[k][1]))
        .collect();
    // Without the gap the robots move exactly as the filter certified.
    let model = if gap {
        ""
    } else {
        "[model]\ngap = [1.0, 1.0, 1.0]\n"
    };
    format!(
        "duration_s = 15.0\nseed = {seed}\n{model}[noise]\nenabled = {noise}\n[safety]\nprofile = \"{profile}\"\nmode = \"{mode}\"\nsafety_distance_m = {ds}\n{robots}[controller.go_to]\ngoals = [{}]\n",
        goals.join(", ")
    )
}

fn check(
    n: usize,
    seed: u64,
    profile: &str,
    mode: &str,
    noise: bool,
    gap: bool,
) -> Result<(), TestCaseError> {
    let ds = 0.15;
    let src = scene(n, seed, profile, mode, noise, gap, ds);
    let scene = Scene::parse(&src, "property.toml").unwrap();
    let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), seed).unwrap();
    let summary = twin.run(|_| {});
    let worst = summary.min_pair_distance_m.unwrap_or(f64::INFINITY);
    let statuses = &summary.safety.status_steps;
    eprintln!(
        "{n} robots, {profile}/{mode}, noise {noise}, gap {gap}, seed {seed}: closest {worst:.4} m, {statuses:?}"
    );
    // Tolerance. The safety stage maps commands through the model's gap and
    // the exact one-step (zero-order-hold) motion of the projection point,
    // so with noise off the robots move as certified up to the contact
    // world's f32 rounding (~2e-7 m per step); the filter forgives 1e-5 m
    // of violation (its state resolution). Measured closest approach with
    // noise off: >= D_s - 1e-6 (worst projection-point deficit 9e-7 m over
    // the cases below), so 1e-3 is loose. With noise the filter sees the
    // camera's view (2 mm per axis) and the run's gap and velocities are
    // perturbed around the nominal the filter compensates: measured worst
    // 0.1470 m, so 0.01.
    let tol = if noise { 0.01 } else { 1e-3 };
    prop_assert!(
        worst >= ds - tol,
        "{n} robots, {profile}/{mode}, noise {noise}, gap {gap}, seed {seed}: two robots {worst:.4} m apart (D_s {ds})"
    );
    prop_assert_eq!(summary.damage_j, 0.0, "damage with barriers on");
    if noise {
        // Noisy views can put a pair a little inside the certified set:
        // the QP is then relaxed to "do not get closer" (counted as
        // `relaxed`), or, if even that fails, braked (`infeasible`).
        prop_assert!(
            statuses.keys().all(|k| matches!(
                k,
                SafetyStatus::Solved | SafetyStatus::Relaxed | SafetyStatus::Infeasible
            )),
            "{statuses:?}"
        );
    } else {
        // Without noise the robots move as certified, except where the
        // exact one-step command would exceed the wheel limits: there the
        // filter falls back part-way to the continuous-time map, whose chord
        // error (d phi^2 / 2, below 0.4 mm) can leave a pair just inside the
        // certified set for a step, which the next QP relaxes (seen: 2 of
        // 450 steps for 45 robots paper/decentralized with the gap, 1 of 450
        // for 34 robots without). Relaxed is tolerated, braked never.
        prop_assert!(
            statuses
                .keys()
                .all(|k| matches!(k, SafetyStatus::Solved | SafetyStatus::Relaxed)),
            "{statuses:?}"
        );
        let relaxed = statuses.get(&SafetyStatus::Relaxed).copied().unwrap_or(0);
        prop_assert!(
            relaxed <= 10,
            "{relaxed} relaxed steps without noise: {statuses:?}"
        );
    }
    Ok(())
}

proptest! {
    // A fixed seed: CI runs the same 24 cases every time (set
    // PROPTEST_CASES higher, or change the seed, to explore more).
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_ba55),
        ..ProptestConfig::default()
    })]

    #[test]
    fn barriers_keep_random_swarms_apart(
        n in 2usize..=50,
        seed in 0u64..1_000_000,
        paper in any::<bool>(),
        central in any::<bool>(),
        noise in any::<bool>(),
        gap in any::<bool>(),
    ) {
        check(n, seed, if paper { "paper" } else { "rps" }, if central { "centralized" } else { "decentralized" }, noise, gap)?;
    }
}

#[test]
fn every_profile_and_mode_at_fifty_robots() {
    for profile in ["paper", "rps"] {
        for mode in ["centralized", "decentralized"] {
            check(50, 7, profile, mode, false, false).unwrap();
            check(50, 7, profile, mode, true, true).unwrap();
        }
    }
}
