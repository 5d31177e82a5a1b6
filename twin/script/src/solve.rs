//! Answers the script's `BARRIER` and `QP` requests with the twin's own
//! solvers: the barrier filter of `twin-barrier` (rps profile) and, for
//! problems it does not cover, clarabel directly.
//!
//! A `BARRIER` request is the single-integrator QP of the rps
//! certificates with exactly the script's parameters: with a speed set it
//! is the filter's rps profile (cubic pair rows, `0.4 gamma m^3` walls, the
//! octagon face by face), whose pruning and clustering are exact; without
//! one (the v1 certificates) the rows are built here and solved as a
//! general QP.

use std::collections::HashMap;
use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use twin_barrier::{BarrierConfig, Boundary, FilterStatus, Profile, SafetyFilter};

use crate::protocol::{BarrierRequest, QpRequest, SolveStatus};

/// The answer to a request.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub status: SolveStatus,
    pub x: Vec<f64>,
    pub solve_time_s: f64,
}

/// Parameter sets kept at most (a script that varies its gain every step
/// gets a new filter each time, not a growing cache).
const MAX_FILTERS: usize = 16;

/// Filters kept between calls, one per distinct parameter set (scripts
/// call the same certificate every step).
#[derive(Default)]
pub struct Solver {
    filters: HashMap<[u64; 15], SafetyFilter>,
}

impl Solver {
    /// Solves a `BARRIER` request; `x` holds `[u_x, u_y]` per point.
    pub fn barrier(&mut self, req: &BarrierRequest) -> Solution {
        let t0 = Instant::now();
        let n = req.points.len();
        let finite = req.safety_distance_m.is_finite()
            && req.gain.is_finite()
            && req
                .boundary
                .iter()
                .chain(&req.faces_mps)
                .all(|v| v.is_finite())
            && req
                .points
                .iter()
                .chain(&req.nominal)
                .flatten()
                .all(|v| v.is_finite());
        if !finite || req.nominal.len() != n {
            return failed(SolveStatus::Invalid, 2 * n, t0);
        }
        let mut out = if req.speed_set {
            self.filter(req)
        } else {
            qp(&barrier_qp(req))
        };
        out.solve_time_s = t0.elapsed().as_secs_f64();
        out
    }

    fn filter(&mut self, req: &BarrierRequest) -> Solution {
        let n = req.points.len();
        if self.filters.len() >= MAX_FILTERS {
            self.filters.clear();
        }
        let filter = match self.filters.entry(key_of(req)) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                let mut b = BarrierConfig::builder(Profile::Rps)
                    .single_integrator()
                    .safety_distance_m(req.safety_distance_m)
                    .gain(req.gain)
                    .octagon_faces_mps(req.faces_mps);
                if req.walls {
                    b = b.boundary(Boundary::from_array(req.boundary));
                }
                match b.build() {
                    Ok(config) => e.insert(SafetyFilter::new(config)),
                    Err(_) => return failed(SolveStatus::Invalid, 2 * n, Instant::now()),
                }
            }
        };
        match filter.filter_positions(&req.points, &req.nominal) {
            Ok(out) => match out.status {
                FilterStatus::Solved => Solution {
                    status: SolveStatus::Solved,
                    x: out.commands.iter().flatten().copied().collect(),
                    solve_time_s: 0.0,
                },
                FilterStatus::Infeasible | FilterStatus::Relaxed => {
                    failed(SolveStatus::Infeasible, 2 * n, Instant::now())
                }
                FilterStatus::NonFiniteInput => failed(SolveStatus::Invalid, 2 * n, Instant::now()),
                FilterStatus::SolverFailed(_) => failed(SolveStatus::Failed, 2 * n, Instant::now()),
            },
            Err(_) => failed(SolveStatus::Invalid, 2 * n, Instant::now()),
        }
    }

    /// Solves a general `QP` request.
    pub fn qp(&mut self, req: &QpRequest) -> Solution {
        qp(req)
    }
}

/// The cache key of a request's parameters.
fn key_of(req: &BarrierRequest) -> [u64; 15] {
    let mut key = [0u64; 15];
    key[0] = u64::from(req.walls);
    key[1] = req.safety_distance_m.to_bits();
    key[2] = req.gain.to_bits();
    for (k, v) in req.boundary.iter().chain(&req.faces_mps).enumerate() {
        key[3 + k] = v.to_bits();
    }
    key
}

fn failed(status: SolveStatus, n: usize, t0: Instant) -> Solution {
    Solution {
        status,
        x: vec![0.0; n],
        solve_time_s: t0.elapsed().as_secs_f64(),
    }
}

/// The rps barrier QP without a speed set, as a general QP:
/// `min 1/2 |u|^2 - u_hat^T u` (the same minimizer as `|u - u_hat|^2`).
#[must_use]
pub fn barrier_qp(req: &BarrierRequest) -> QpRequest {
    let n = req.points.len();
    let nv = 2 * n;
    let d2 = req.safety_distance_m * req.safety_distance_m;
    let mut a = Vec::new();
    let mut b = Vec::new();
    let mut row = |entries: &[(usize, f64)], rhs: f64| {
        let start = a.len();
        a.resize(start + nv, 0.0);
        for &(c, v) in entries {
            a[start + c] = v;
        }
        b.push(rhs);
    };
    for i in 0..n {
        for j in i + 1..n {
            let e = [
                req.points[i][0] - req.points[j][0],
                req.points[i][1] - req.points[j][1],
            ];
            let h = e[0] * e[0] + e[1] * e[1] - d2;
            row(
                &[
                    (2 * i, -2.0 * e[0]),
                    (2 * i + 1, -2.0 * e[1]),
                    (2 * j, 2.0 * e[0]),
                    (2 * j + 1, 2.0 * e[1]),
                ],
                req.gain * h * h * h,
            );
        }
    }
    if req.walls {
        let [x_min, x_max, y_min, y_max] = req.boundary;
        let half = req.safety_distance_m / 2.0;
        let wall = |m: f64| 0.4 * req.gain * m * m * m;
        for (k, p) in req.points.iter().enumerate() {
            row(&[(2 * k + 1, 1.0)], wall(y_max - half - p[1]));
            row(&[(2 * k + 1, -1.0)], wall(p[1] - y_min - half));
            row(&[(2 * k, 1.0)], wall(x_max - half - p[0]));
            row(&[(2 * k, -1.0)], wall(p[0] - x_min - half));
        }
    }
    QpRequest {
        n: nv,
        h: None,
        f: req.nominal.iter().flatten().map(|v| -v).collect(),
        a,
        b,
    }
}

/// `min 1/2 x^T H x + f^T x` subject to `A x <= b`, with clarabel.
#[must_use]
pub fn qp(req: &QpRequest) -> Solution {
    let t0 = Instant::now();
    let n = req.n;
    let m = req.b.len();
    let sizes_ok =
        req.f.len() == n && req.a.len() == m * n && req.h.as_ref().is_none_or(|h| h.len() == n * n);
    let finite = req
        .h
        .iter()
        .flatten()
        .chain(&req.f)
        .chain(&req.a)
        .chain(&req.b)
        .all(|v| v.is_finite());
    if !sizes_ok || !finite || n == 0 {
        return failed(SolveStatus::Invalid, n, t0);
    }
    // Upper triangle of the symmetric part of H, column by column.
    let p = match &req.h {
        None => CscMatrix::identity(n),
        Some(h) => {
            let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
            for c in 0..n {
                for r in 0..=c {
                    let v = 0.5 * (h[r * n + c] + h[c * n + r]);
                    if v != 0.0 {
                        rows.push(r);
                        cols.push(c);
                        vals.push(v);
                    }
                }
            }
            CscMatrix::new_from_triplets(n, n, rows, cols, vals)
        }
    };
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..m {
        for c in 0..n {
            let v = req.a[r * n + c];
            if v != 0.0 {
                rows.push(r);
                cols.push(c);
                vals.push(v);
            }
        }
    }
    let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
    // Tight tolerances: scripts compare these answers with their own.
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .expect("static settings are valid");
    let cones = [NonnegativeConeT(m)];
    let Ok(mut solver) = DefaultSolver::new(&p, &req.f, &a, &req.b, &cones, settings) else {
        return failed(SolveStatus::Invalid, n, t0);
    };
    solver.solve();
    let x = &solver.solution.x;
    // Near the tight tolerances clarabel may stop short ("insufficient
    // progress") at a point that is optimal to the last digits it can
    // resolve: accept it when it is feasible.
    let feasible = (0..m).all(|r| {
        let lhs: f64 = req.a[r * n..(r + 1) * n]
            .iter()
            .zip(x)
            .map(|(a, v)| a * v)
            .sum();
        lhs <= req.b[r] + 1e-8 * (1.0 + req.b[r].abs())
    });
    let status = match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => SolveStatus::Solved,
        SolverStatus::InsufficientProgress | SolverStatus::MaxIterations if feasible => {
            SolveStatus::Solved
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            SolveStatus::Infeasible
        }
        _ => SolveStatus::Failed,
    };
    if status != SolveStatus::Solved {
        return failed(status, n, t0);
    }
    Solution {
        status,
        x: solver.solution.x.clone(),
        solve_time_s: t0.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// v1's certificate has pair rows only (no speed set): random crowds
    /// of up to 10 points must solve, and the answer must satisfy every row.
    #[test]
    fn pair_rows_without_a_speed_set_solve() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for case in 0..300 {
            let n = 2 + case % 9;
            let mut points: Vec<[f64; 2]> = Vec::new();
            while points.len() < n {
                let q = [rng.random_range(-0.7..0.7), rng.random_range(-0.42..0.42)];
                if points
                    .iter()
                    .all(|p| (p[0] - q[0]).hypot(p[1] - q[1]) > 0.16)
                {
                    points.push(q);
                }
            }
            let nominal = (0..n)
                .map(|_| [rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)])
                .collect();
            let req = BarrierRequest {
                walls: case % 2 == 0,
                speed_set: false,
                safety_distance_m: 0.17,
                gain: 100.0,
                boundary: [-1.6, 1.6, -1.0, 1.0],
                faces_mps: [0.0; 8],
                points,
                nominal,
            };
            let q = barrier_qp(&req);
            let sol = qp(&q);
            assert_eq!(sol.status, SolveStatus::Solved, "case {case}");
            for (r, b) in q.a.chunks(q.n).zip(&q.b) {
                let lhs: f64 = r.iter().zip(&sol.x).map(|(a, x)| a * x).sum();
                assert!(lhs <= b + 1e-8, "case {case}: {lhs} > {b}");
            }
        }
    }
}
