//! Polishing of clarabel's answer to the exact optimum.
//!
//! An interior-point solution keeps every row a little away from its bound
//! (slack times multiplier is about the final barrier parameter), so a row
//! that is *almost* active at the optimum biases the answer by up to
//! 1e-5 m/s. Polishing guesses the active set `S` from the solution (rows
//! whose multiplier exceeds their slack) and projects `u_hat` onto
//! `{u : a_r^T u = b_r, r in S}` by solving the KKT system
//!
//! ```text
//! [ I    A_S^T    ] [ u      ]   [ u_hat ]
//! [ A_S  -delta I ] [ lambda ] = [ b_S   ]
//! ```
//!
//! with clarabel's sparse LDL^T (`qdldl`, AMD ordering; `delta = 1e-9`
//! makes it quasidefinite even when active rows are dependent, as in an
//! over-braced contact graph, and three steps of iterative refinement
//! remove its effect). The result is accepted only if it satisfies
//! the KKT conditions, every row holding and `lambda >= 0`: then it is the
//! unique optimum up to rounding. Otherwise a few active-set steps follow
//! (rows with negative multipliers leave `S`, violated rows join it), and if
//! those do not settle, clarabel's answer stands.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

use crate::rows::Row;

/// Rows must hold to this (m/s) and multipliers be above minus this.
const KKT_TOL: f64 = 1e-10;
/// Active-set steps before giving up (clarabel's answer is kept then).
const ROUNDS: usize = 6;
/// Regularisation of the multiplier block.
const DELTA: f64 = 1e-9;
/// Refinement steps against the unregularised system.
const REFINE_STEPS: usize = 3;

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct Polisher {
    in_set: Vec<bool>,
    set: Vec<usize>,
    lambda: Vec<f64>,
    u: Vec<[f64; 2]>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    rhs: Vec<f64>,
}

impl Polisher {
    /// Try to replace `u` (clarabel's answer) by the exact optimum of
    /// `min sum |u_k - u_hat_k|^2 s.t. rows`, given clarabel's slacks `s`
    /// and multipliers `z` (one per row). Returns whether it did.
    pub(crate) fn polish(
        &mut self,
        u_hat: &[[f64; 2]],
        rows: &[Row],
        s: &[f64],
        z: &[f64],
        u: &mut [[f64; 2]],
    ) -> bool {
        self.in_set.clear();
        self.in_set.extend((0..rows.len()).map(|r| z[r] > s[r]));
        for _ in 0..ROUNDS {
            if !self.solve_set(u_hat, rows) {
                return false;
            }
            let mut changed = false;
            for (r, row) in rows.iter().enumerate() {
                if self.in_set[r] && self.lambda[r] < -KKT_TOL {
                    self.in_set[r] = false;
                    changed = true;
                } else if !self.in_set[r] && row.excess(&self.u) > KKT_TOL {
                    self.in_set[r] = true;
                    changed = true;
                }
            }
            if !changed {
                // Rows in the set hold with equality unless they are
                // dependent and inconsistent: check them all.
                if rows.iter().any(|r| r.excess(&self.u) > KKT_TOL) {
                    return false;
                }
                u.copy_from_slice(&self.u);
                return true;
            }
        }
        false
    }

    /// Project `u_hat` onto the rows in the set: `self.u`, `self.lambda`.
    fn solve_set(&mut self, u_hat: &[[f64; 2]], rows: &[Row]) -> bool {
        let nv = 2 * u_hat.len();
        self.set.clear();
        self.set.extend((0..rows.len()).filter(|&r| self.in_set[r]));
        let m = self.set.len();
        self.u.clear();
        self.u.extend_from_slice(u_hat);
        self.lambda.clear();
        self.lambda.resize(rows.len(), 0.0);
        if m == 0 {
            return true;
        }
        // Upper triangle of the KKT matrix, column by column.
        self.colptr.clear();
        self.rowval.clear();
        self.nzval.clear();
        self.colptr.push(0);
        for v in 0..nv {
            self.rowval.push(v);
            self.nzval.push(1.0);
            self.colptr.push(self.rowval.len());
        }
        for (k, &r) in self.set.iter().enumerate() {
            let row = &rows[r];
            let mut blocks = [(row.i, row.a_i), (row.j.unwrap_or(usize::MAX), row.a_j)];
            blocks.sort_by_key(|b| b.0);
            for (robot, a) in blocks {
                if robot != usize::MAX {
                    for (c, &v) in a.iter().enumerate() {
                        self.rowval.push(2 * robot + c);
                        self.nzval.push(v);
                    }
                }
            }
            self.rowval.push(nv + k);
            self.nzval.push(-DELTA);
            self.colptr.push(self.rowval.len());
        }
        let kkt = CscMatrix::new(
            nv + m,
            nv + m,
            self.colptr.clone(),
            self.rowval.clone(),
            self.nzval.clone(),
        );
        let mut signs = vec![1i8; nv + m];
        signs[nv..].fill(-1);
        let Ok(settings) = QDLDLSettingsBuilder::default().Dsigns(signs).build() else {
            return false;
        };
        let Ok(mut ldl) = QDLDLFactorisation::new(&kkt, Some(settings)) else {
            return false;
        };
        // Solve, then refine against the unregularised system: the
        // regularisation's error shrinks by a factor of about delta per step.
        for step in 0..=REFINE_STEPS {
            self.rhs.clear();
            for (k, uh) in u_hat.iter().enumerate() {
                // Residual of u + A^T lambda = u_hat.
                self.rhs
                    .extend([uh[0] - self.u[k][0], uh[1] - self.u[k][1]]);
            }
            for &r in &self.set {
                let row = &rows[r];
                let l = self.lambda[r];
                for (robot, a) in [(Some(row.i), row.a_i), (row.j, row.a_j)] {
                    if let Some(robot) = robot {
                        self.rhs[2 * robot] -= a[0] * l;
                        self.rhs[2 * robot + 1] -= a[1] * l;
                    }
                }
            }
            // Residual of A u = b.
            self.rhs
                .extend(self.set.iter().map(|&r| -rows[r].excess(&self.u)));
            if step > 0 && self.rhs.iter().all(|v| v.abs() <= 1e-15) {
                break;
            }
            ldl.solve(&mut self.rhs);
            if !self.rhs.iter().all(|v| v.is_finite()) {
                return false;
            }
            for (k, u) in self.u.iter_mut().enumerate() {
                u[0] += self.rhs[2 * k];
                u[1] += self.rhs[2 * k + 1];
            }
            for (k, &r) in self.set.iter().enumerate() {
                self.lambda[r] += self.rhs[nv + k];
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::ConstraintKind;

    fn row(i: usize, a_i: [f64; 2], j: Option<(usize, [f64; 2])>, b: f64) -> Row {
        Row {
            kind: ConstraintKind::Speed { robot: i },
            i,
            a_i,
            j: j.map(|(j, _)| j),
            a_j: j.map_or([0.0; 2], |(_, a)| a),
            b,
        }
    }

    #[test]
    fn polishes_a_slightly_interior_answer_to_the_vertex() {
        // u0x - u1x <= 0.1 and u0y <= 0: u_hat (0.1, 0.1), (-0.1, 0)
        // -> (0.05, 0), (-0.05, 0).
        let rows = [
            row(0, [1.0, 0.0], Some((1, [-1.0, 0.0])), 0.1),
            row(0, [0.0, 1.0], None, 0.0),
        ];
        let u_hat = [[0.1, 0.1], [-0.1, 0.0]];
        let mut u = [[0.049_99, -1e-6], [-0.049_99, 0.0]];
        let s = [2e-5, 1e-6];
        let z = [0.05, 0.1];
        assert!(Polisher::default().polish(&u_hat, &rows, &s, &z, &mut u));
        assert!(
            (u[0][0] - 0.05).abs() < 1e-12 && u[0][1].abs() < 1e-12,
            "{u:?}"
        );
        assert!((u[1][0] + 0.05).abs() < 1e-12);
    }

    #[test]
    fn corrects_a_wrong_active_set_and_handles_dependent_rows() {
        // Claiming x <= 1 active for u_hat = (0, 0) needs lambda < 0: the
        // active-set step drops it and lands on u_hat.
        let rows = [row(0, [1.0, 0.0], None, 1.0)];
        let mut u = [[0.5, 0.0]];
        assert!(Polisher::default().polish(&[[0.0, 0.0]], &rows, &[0.0], &[1.0], &mut u));
        assert_eq!(u, [[0.0, 0.0]]);
        // Dependent active rows (the same row twice): the regularised
        // system still has the projection as its answer.
        let rows = [
            row(0, [1.0, 0.0], None, -1.0),
            row(0, [1.0, 0.0], None, -1.0),
        ];
        let mut u = [[-0.9, 0.0]];
        assert!(Polisher::default().polish(&[[0.0, 0.0]], &rows, &[0.0; 2], &[1.0; 2], &mut u));
        assert!((u[0][0] + 1.0).abs() < 1e-12 && u[0][1] == 0.0, "{u:?}");
    }
}
