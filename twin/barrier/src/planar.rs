//! Exact projection onto a polygon: `min |u - u_hat|^2 s.t. a_k^T u <= b_k`,
//! `u` in R^2. Used for the decentralized QPs and one-robot clusters.
//!
//! Incremental (Seidel-style) algorithm, as in RVO2's `linearProgram2`: keep
//! the optimum `u_k` of the first `k` rows. If `u_k` satisfies row `k + 1`,
//! it stays optimal. Otherwise the new optimum lies on the line
//! `a_{k+1}^T u = b_{k+1}` (the objective is strictly convex, so the segment
//! from `u_k` to the new optimum crosses the line and the crossing point is no
//! worse), and on that line the problem is one-dimensional: the projection
//! of `u_hat` onto the line, clamped to the interval the first `k` rows cut
//! out of it. Empty interval: infeasible. `O(m^2)` worst case for `m` rows,
//! exact up to rounding; the result is re-checked against every row.

use crate::rows::dot;

/// Rows are accepted as satisfied up to this excess (m/s).
const FEAS_TOL_MPS: f64 = 1e-12;
/// The returned point satisfies every row up to this excess (m/s).
const CHECK_TOL_MPS: f64 = 1e-9;

/// Outcome of [`project`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Planar {
    /// The unique optimum.
    Solved([f64; 2]),
    /// No point satisfies every row.
    Infeasible,
    /// Rounding broke the result (not seen in tests; the caller falls back).
    Failed,
}

/// Project `u_hat` onto `{u : a_k^T u <= b_k}`. Normals must be unit or zero.
pub(crate) fn project(u_hat: [f64; 2], rows: &[([f64; 2], f64)]) -> Planar {
    let mut u = u_hat;
    for (k, &(a, b)) in rows.iter().enumerate() {
        if a == [0.0; 2] {
            if b < -FEAS_TOL_MPS {
                return Planar::Infeasible;
            }
            continue;
        }
        if dot(a, u) <= b + FEAS_TOL_MPS {
            continue;
        }
        // Closest point of the line to u_hat, and the line's direction.
        let s = b - dot(a, u_hat);
        let p0 = [u_hat[0] + s * a[0], u_hat[1] + s * a[1]];
        let dir = [-a[1], a[0]];
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for &(aj, bj) in &rows[..k] {
            if aj == [0.0; 2] {
                continue;
            }
            let den = dot(aj, dir);
            let num = bj - dot(aj, p0);
            if den.abs() <= 1e-12 {
                // Parallel: the whole line is on one side of row j.
                if num < -FEAS_TOL_MPS {
                    return Planar::Infeasible;
                }
                continue;
            }
            let t = num / den;
            if den > 0.0 {
                hi = hi.min(t)
            } else {
                lo = lo.max(t)
            }
        }
        let t = if lo <= hi {
            0.0f64.max(lo).min(hi)
        } else if lo - hi <= 1e-9 {
            0.5 * (lo + hi)
        } else {
            return Planar::Infeasible;
        };
        u = [p0[0] + t * dir[0], p0[1] + t * dir[1]];
    }
    let ok = u.iter().all(|v| v.is_finite())
        && rows.iter().all(|&(a, b)| dot(a, u) <= b + CHECK_TOL_MPS);
    if ok {
        Planar::Solved(u)
    } else {
        Planar::Failed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: f64 = std::f64::consts::FRAC_1_SQRT_2;

    #[test]
    fn feasible_point_is_returned_unchanged() {
        let rows = [([1.0, 0.0], 1.0), ([0.0, 1.0], 1.0)];
        assert_eq!(project([0.3, -0.7], &rows), Planar::Solved([0.3, -0.7]));
    }

    #[test]
    fn projection_onto_one_half_plane() {
        // x + y <= 0 (unit normal): (1, 1) -> (0, 0).
        let Planar::Solved(u) = project([1.0, 1.0], &[([S, S], 0.0)]) else {
            panic!()
        };
        assert!(u[0].abs() < 1e-15 && u[1].abs() < 1e-15, "{u:?}");
    }

    #[test]
    fn projection_onto_a_vertex() {
        // x <= 1, y <= 2, from (3, 5): the corner (1, 2).
        let rows = [([1.0, 0.0], 1.0), ([0.0, 1.0], 2.0)];
        assert_eq!(project([3.0, 5.0], &rows), Planar::Solved([1.0, 2.0]));
        // The other order of rows gives the same answer.
        let rows = [([0.0, 1.0], 2.0), ([1.0, 0.0], 1.0)];
        assert_eq!(project([3.0, 5.0], &rows), Planar::Solved([1.0, 2.0]));
    }

    #[test]
    fn infeasible_and_degenerate_rows() {
        // x <= -1 and -x <= -1 (x >= 1).
        let rows = [([1.0, 0.0], -1.0), ([-1.0, 0.0], -1.0)];
        assert_eq!(project([0.0, 0.0], &rows), Planar::Infeasible);
        assert_eq!(
            project([0.0, 0.0], &[([0.0, 0.0], -1.0)]),
            Planar::Infeasible
        );
        assert_eq!(
            project([0.5, 0.0], &[([0.0, 0.0], 0.0)]),
            Planar::Solved([0.5, 0.0])
        );
        // Three rows through one point: still that point.
        let rows = [([1.0, 0.0], 0.0), ([0.0, 1.0], 0.0), ([S, S], 0.0)];
        let Planar::Solved(u) = project([1.0, 1.0], &rows) else {
            panic!()
        };
        assert!(u[0].abs() < 1e-12 && u[1].abs() < 1e-12);
    }

    /// The exact projection against clarabel (polished) on random polygons.
    #[test]
    fn agrees_with_clarabel_on_random_instances() {
        use crate::output::ConstraintKind;
        use crate::qp::{ClarabelQp, QpOutcome};
        use crate::rows::{LimitRows, Row};
        use rand::{RngExt, SeedableRng};

        let cfg = crate::BarrierConfig::builder(crate::Profile::Paper)
            .speed_limit_mps(10.0)
            .build()
            .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut qp = ClarabelQp::default();
        let mut out = Vec::new();
        let mut worst = 0.0f64;
        for case in 0..500 {
            let m = rng.random_range(1..30);
            let infeasible = case % 10 == 0;
            let mut rows: Vec<([f64; 2], f64)> = (0..m)
                .map(|_| {
                    let (s, c) = rng.random_range(-3.2..3.2f64).sin_cos();
                    ([c, s], rng.random_range(0.0..1.0))
                })
                .collect();
            if infeasible {
                // x >= 0.2 and x <= -0.2 somewhere in the list.
                let k = rng.random_range(0..=rows.len());
                rows.insert(k, ([-1.0, 0.0], -0.2));
                rows.push(([1.0, 0.0], -0.2));
            }
            let u_hat = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
            let mine = project(u_hat, &rows);
            let as_rows: Vec<Row> = rows
                .iter()
                .map(|&(a_i, b)| Row {
                    kind: ConstraintKind::Speed { robot: 0 },
                    i: 0,
                    a_i,
                    j: None,
                    a_j: [0.0; 2],
                    b,
                })
                .collect();
            let lim = [LimitRows::new(&cfg, 0.0)];
            let theirs = qp.solve(&[u_hat], &as_rows, &lim, &mut out);
            match (mine, theirs) {
                (Planar::Solved(u), QpOutcome::Solved) => {
                    worst = worst.max((u[0] - out[0][0]).hypot(u[1] - out[0][1]));
                }
                (Planar::Infeasible, QpOutcome::Infeasible) => assert!(infeasible),
                other => panic!("case {case}: {other:?}"),
            }
        }
        assert!(worst < 1e-9, "worst disagreement {worst:e} m/s");
    }
}
