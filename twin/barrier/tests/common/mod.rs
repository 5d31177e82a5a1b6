//! Random scenes and the kinematic integrator the twin uses (dt = 1/30 s).
#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use twin_barrier::{BarrierConfig, Dynamics, SafetyFilter};
use twin_control::mapping::{projection_point, si_to_uni};

/// The twin's step.
pub const DT_S: f64 = 1.0 / 30.0;

/// Robots, their goals and the arena.
#[derive(Clone, Debug)]
pub struct Scene {
    pub poses: Vec<[f64; 3]>,
    pub goals: Vec<[f64; 2]>,
    /// Square arena `[-half, half]^2`.
    pub half_m: f64,
}

/// `n` robots placed at random at least `spacing_m` apart (between the
/// certified points) inside `[-half + margin, half - margin]^2`, goals
/// through each other: either antipodal swaps or a random permutation of
/// the starts.
pub fn random_scene(seed: u64, n: usize, spacing_m: f64, margin_m: f64, d_m: f64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let half = (n as f64 * 3.0 * spacing_m * spacing_m)
        .sqrt()
        .max(2.0 * spacing_m)
        * 0.5
        + margin_m;
    let inner = half - margin_m;
    let mut poses: Vec<[f64; 3]> = Vec::with_capacity(n);
    let mut tries = 0;
    while poses.len() < n {
        tries += 1;
        assert!(tries < 1_000_000, "could not place {n} robots");
        let pose = [
            rng.random_range(-inner..inner),
            rng.random_range(-inner..inner),
            rng.random_range(-3.1..3.1),
        ];
        let p = projection_point(pose, d_m);
        let ok = p[0].abs() < inner
            && p[1].abs() < inner
            && poses.iter().all(|q| {
                let pq = projection_point(*q, d_m);
                (p[0] - pq[0]).hypot(p[1] - pq[1]) >= spacing_m
            });
        if ok {
            poses.push(pose);
        }
    }
    let goals = if rng.random_bool(0.5) {
        poses.iter().map(|p| [-p[0], -p[1]]).collect()
    } else {
        let mut idx: Vec<usize> = (0..n).collect();
        for k in (1..n).rev() {
            idx.swap(k, rng.random_range(0..=k));
        }
        idx.iter().map(|&k| [poses[k][0], poses[k][1]]).collect()
    };
    Scene {
        poses,
        goals,
        half_m: half,
    }
}

/// Nominal commands: P-control of the certified point to the goal, limited
/// to `limit_mps`; unicycles get it through the projection mapping.
pub fn nominal(cfg: &BarrierConfig, scene: &Scene, limit_mps: f64) -> Vec<[f64; 2]> {
    let d = match cfg.dynamics() {
        Dynamics::SingleIntegrator => 0.0,
        Dynamics::Unicycle {
            projection_distance_m,
        } => projection_distance_m,
    };
    scene
        .poses
        .iter()
        .zip(&scene.goals)
        .map(|(pose, g)| {
            let p = projection_point(*pose, d);
            let mut u = [g[0] - p[0], g[1] - p[1]];
            let n = u[0].hypot(u[1]);
            if n > limit_mps {
                u = [u[0] * limit_mps / n, u[1] * limit_mps / n];
            }
            match cfg.dynamics() {
                Dynamics::SingleIntegrator => u,
                Dynamics::Unicycle { .. } => si_to_uni(u, *pose, d),
            }
        })
        .collect()
}

/// One Euler step, as in the twin: `x += dt (v cos th, v sin th), th += dt w`.
pub fn integrate(dynamics: Dynamics, poses: &mut [[f64; 3]], commands: &[[f64; 2]]) {
    for (p, c) in poses.iter_mut().zip(commands) {
        match dynamics {
            Dynamics::SingleIntegrator => {
                p[0] += DT_S * c[0];
                p[1] += DT_S * c[1];
            }
            Dynamics::Unicycle { .. } => {
                p[0] += DT_S * c[0] * p[2].cos();
                p[1] += DT_S * c[0] * p[2].sin();
                p[2] += DT_S * c[1];
            }
        }
    }
}

/// Smallest distance between certified points and between robot centres.
pub fn min_distances(cfg: &BarrierConfig, poses: &[[f64; 3]]) -> (f64, f64) {
    let d = match cfg.dynamics() {
        Dynamics::SingleIntegrator => 0.0,
        Dynamics::Unicycle {
            projection_distance_m,
        } => projection_distance_m,
    };
    let (mut point, mut centre) = (f64::INFINITY, f64::INFINITY);
    for i in 0..poses.len() {
        for j in i + 1..poses.len() {
            let (pi, pj) = (projection_point(poses[i], d), projection_point(poses[j], d));
            point = point.min((pi[0] - pj[0]).hypot(pi[1] - pj[1]));
            centre = centre.min((poses[i][0] - poses[j][0]).hypot(poses[i][1] - poses[j][1]));
        }
    }
    (point, centre)
}

/// Run `steps` steps under `filter`; returns the smallest distances seen
/// (certified points, centres) and the number of modified robot-steps.
pub fn simulate(
    filter: &mut SafetyFilter,
    scene: &mut Scene,
    steps: usize,
    limit_mps: f64,
) -> (f64, f64, u64) {
    let cfg = filter.config().clone();
    let (mut point, mut centre) = min_distances(&cfg, &scene.poses);
    for _ in 0..steps {
        let u_hat = nominal(&cfg, scene, limit_mps);
        let out = filter.filter(&scene.poses, &u_hat).expect("sizes match");
        assert!(out.commands.iter().flatten().all(|v| v.is_finite()));
        let cmds = out.commands.clone();
        integrate(cfg.dynamics(), &mut scene.poses, &cmds);
        let (p, c) = min_distances(&cfg, &scene.poses);
        point = point.min(p);
        centre = centre.min(c);
    }
    (point, centre, filter.counters().modified_robot_steps)
}
