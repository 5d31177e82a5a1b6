//! Minimal invasiveness: when no row is near active, the user's command
//! comes back bit for bit and no solver runs.

mod common;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_barrier::{BarrierConfig, Boundary, Mode, Profile, SafetyFilter};

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]

    /// Robots farther apart than the pruning radius `r*`, far from the walls,
    /// commands inside the speed set: `u* = u_hat` exactly.
    #[test]
    fn far_from_every_barrier_nothing_changes(
        seed in any::<u64>(),
        n in 0usize..=60,
        rps in any::<bool>(),
        unicycle in any::<bool>(),
        decentralized in any::<bool>(),
    ) {
        let profile = if rps { Profile::Rps } else { Profile::Paper };
        let mode = if decentralized { Mode::Decentralized } else { Mode::Centralized };
        let mut b = BarrierConfig::builder(profile).mode(mode);
        if unicycle {
            b = b.unicycle();
        }
        let probe = b.clone().boundary(Boundary::from_array([-99.0, 99.0, -99.0, 99.0])).build().unwrap();
        let spacing = 1.05 * probe.prune_radius_m() + 0.2;
        let d = match probe.dynamics() {
            twin_barrier::Dynamics::Unicycle { projection_distance_m } => projection_distance_m,
            twin_barrier::Dynamics::SingleIntegrator => 0.0,
        };
        let s = common::random_scene(seed, n, spacing, 0.0, d);
        let wall = s.half_m + 2.0;
        let cfg = b.boundary(Boundary::from_array([-wall, wall, -wall, wall])).build().unwrap();
        // Commands well inside the speed set (|u| <= alpha / 2), any heading.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = 0.5 * cfg.speed_limit_mps() * std::f64::consts::FRAC_1_SQRT_2;
        let cmds: Vec<[f64; 2]> = (0..n)
            .map(|_| [rng.random_range(-a..a), rng.random_range(-a..a)])
            .collect();
        // As unicycle commands, keep the projection point's speed inside too.
        let cmds: Vec<[f64; 2]> = if unicycle {
            cmds.iter().map(|c| [c[0], c[1] / d]).collect()
        } else {
            cmds
        };
        let mut f = SafetyFilter::new(cfg);
        let out = f.filter(&s.poses, &cmds).unwrap();
        prop_assert_eq!(&out.commands, &cmds);
        prop_assert!(out.modified.iter().all(|m| !m));
        prop_assert_eq!(out.stats.clarabel_solves + out.stats.planar_solves, 0);
    }
}
