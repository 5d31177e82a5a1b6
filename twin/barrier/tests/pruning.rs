//! Exact pruning: the pruned, clustered, lazily solved QP gives the dense
//! QP's answer (every pair row, one clarabel problem) within 1e-6 m/s.

mod common;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_barrier::{BarrierConfig, Boundary, Dynamics, Obstacle, Profile, SafetyFilter};
use twin_control::mapping::uni_to_si;

const AGREE_MPS: f64 = 1e-6;

#[derive(Clone, Copy, Debug)]
struct Setup {
    profile: Profile,
    unicycle: bool,
    walls_half_m: Option<f64>,
    obstacles: bool,
}

impl Setup {
    /// `pruning = false` is the dense baseline; `planar` picks the solver of
    /// one-robot clusters.
    fn config(self, pruning: bool, planar: bool) -> BarrierConfig {
        let mut b = BarrierConfig::builder(self.profile)
            .pruning(pruning)
            .planar_singletons(planar);
        if self.unicycle {
            b = b.unicycle();
        }
        if let Some(h) = self.walls_half_m {
            b = b.boundary(Boundary::from_array([-h, h, -h, h]));
        }
        if self.obstacles {
            b = b
                .obstacle(Obstacle::Point {
                    centre_m: [0.0, 0.0],
                    radius_m: 0.05,
                })
                .obstacle(Obstacle::Segment {
                    start_m: [-0.5, 0.6],
                    end_m: [0.5, 0.7],
                });
        }
        b.build().unwrap()
    }
}

fn projection_distance(cfg: &BarrierConfig) -> f64 {
    match cfg.dynamics() {
        Dynamics::SingleIntegrator => 0.0,
        Dynamics::Unicycle {
            projection_distance_m,
        } => projection_distance_m,
    }
}

/// Random commands up to 1.5 times the speed limit (some beyond it).
fn random_commands(cfg: &BarrierConfig, rng: &mut ChaCha8Rng, n: usize) -> Vec<[f64; 2]> {
    let a = 1.5 * cfg.speed_limit_mps();
    let d = projection_distance(cfg);
    (0..n)
        .map(|_| match cfg.dynamics() {
            Dynamics::SingleIntegrator => [rng.random_range(-a..a), rng.random_range(-a..a)],
            Dynamics::Unicycle { .. } => [rng.random_range(-a..a), rng.random_range(-a / d..a / d)],
        })
        .collect()
}

/// Commands as single-integrator velocities, to compare in m/s.
fn si(cfg: &BarrierConfig, poses: &[[f64; 3]], cmds: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let d = projection_distance(cfg);
    match cfg.dynamics() {
        Dynamics::SingleIntegrator => cmds.to_vec(),
        Dynamics::Unicycle { .. } => poses
            .iter()
            .zip(cmds)
            .map(|(p, c)| uni_to_si(*c, *p, d))
            .collect(),
    }
}

fn max_gap(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .fold(0.0, f64::max)
}

fn setup(
    rps: bool,
    unicycle: bool,
    walls: bool,
    obstacles: bool,
    n: usize,
    seed: u64,
) -> (Setup, common::Scene) {
    let profile = if rps { Profile::Rps } else { Profile::Paper };
    let probe = Setup {
        profile,
        unicycle,
        walls_half_m: None,
        obstacles: false,
    }
    .config(true, true);
    let ds = probe.si_safety_distance_m();
    let scene = common::random_scene(seed, n, ds * 1.02, ds, projection_distance(&probe));
    let walls_half_m = walls.then_some(scene.half_m);
    (
        Setup {
            profile,
            unicycle,
            walls_half_m,
            obstacles,
        },
        scene,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// One call on a random packed scene: pruned (planar or clarabel for
    /// one-robot clusters) against dense.
    #[test]
    fn pruned_equals_dense_on_random_scenes(
        seed in any::<u64>(),
        n in 2usize..=50,
        rps in any::<bool>(),
        unicycle in any::<bool>(),
        walls in any::<bool>(),
        obstacles in any::<bool>(),
    ) {
        let (setup, mut s) = setup(rps, unicycle, walls, obstacles, n, seed);
        let cfg = setup.config(true, true);
        if obstacles {
            // Drop robots that start inside an obstacle's clearance.
            let d = projection_distance(&cfg);
            let keep = |p: &[f64; 3]| {
                let q = twin_control::mapping::projection_point(*p, d);
                q[0].hypot(q[1]) > 0.05 + cfg.si_safety_distance_m() && !(q[0].abs() < 0.5 + cfg.si_safety_distance_m() && q[1] > 0.4)
            };
            s.poses.retain(keep);
        }
        let n = s.poses.len();
        prop_assume!(n >= 2);
        let cmds = random_commands(&cfg, &mut ChaCha8Rng::seed_from_u64(seed), n);
        let dense = SafetyFilter::new(setup.config(false, false)).filter(&s.poses, &cmds).unwrap().clone();
        // An infeasible dense QP brakes everyone; the pruned one only the
        // infeasible cluster (documented), so only feasible scenes compare.
        prop_assert_eq!(dense.status, twin_barrier::FilterStatus::Solved);
        let dense_si = si(&cfg, &s.poses, &dense.commands);
        for planar in [true, false] {
            let mut f = SafetyFilter::new(setup.config(true, planar));
            let out = f.filter(&s.poses, &cmds).unwrap();
            prop_assert_eq!(out.status, dense.status);
            let gap = max_gap(&si(&cfg, &s.poses, &out.commands), &dense_si);
            prop_assert!(
                gap <= AGREE_MPS,
                "planar={planar}: gap {gap:e} m/s, rows kept {} of {}",
                out.stats.rows_kept,
                out.stats.rows_unpruned
            );
        }
    }

    /// Along a trajectory, so the working set starts from the last call's.
    #[test]
    fn pruned_equals_dense_along_trajectories(
        seed in any::<u64>(),
        n in 2usize..=25,
        rps in any::<bool>(),
        unicycle in any::<bool>(),
    ) {
        let (setup, mut s) = setup(rps, unicycle, true, false, n, seed);
        let cfg = setup.config(true, true);
        let (mut pruned, mut dense) = (SafetyFilter::new(cfg.clone()), SafetyFilter::new(setup.config(false, false)));
        for _ in 0..15 {
            let cmds = common::nominal(&cfg, &s, cfg.speed_limit_mps());
            let a = pruned.filter(&s.poses, &cmds).unwrap().commands.clone();
            let b = dense.filter(&s.poses, &cmds).unwrap();
            let gap = max_gap(&si(&cfg, &s.poses, &a), &si(&cfg, &s.poses, &b.commands));
            prop_assert!(gap <= AGREE_MPS, "gap {gap:e} m/s");
            common::integrate(cfg.dynamics(), &mut s.poses, &a);
        }
    }
}
