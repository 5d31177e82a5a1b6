//! Polishing of clarabel's answer to the exact optimum.
//!
//! An interior-point solution keeps every row a little away from its bound
//! (slack times multiplier is about the final barrier parameter), so a row
//! that is *almost* active at the optimum biases the answer by up to
//! 1e-5 m/s. Polishing guesses the active set `S` from the solution (rows
//! whose multiplier exceeds their slack), projects `u_hat` onto
//! `{u : a_r^T u = b_r, r in S}`:
//!
//! ```text
//! u = u_hat - A_S^T lambda,   (A_S A_S^T) lambda = A_S u_hat - b_S,
//! ```
//!
//! and accepts it only if it satisfies the KKT conditions: every row holds
//! and `lambda >= 0`. Then it is the unique optimum up to rounding. `A_S A_S^T`
//! couples rows that share a robot, so it is factored (dense Cholesky) per
//! connected component of the active rows, which are small.

use crate::rows::{Row, dot};

/// Rows must hold to this (m/s) and multipliers be above minus this.
const KKT_TOL: f64 = 1e-11;
/// Active-set steps before giving up (clarabel's answer is kept then).
const ROUNDS: usize = 6;

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct Polisher {
    in_set: Vec<bool>,
    dropped: Vec<bool>,
    lambda: Vec<f64>,
    parent: Vec<usize>,
    keyed: Vec<(usize, usize)>,
    set: Vec<usize>,
    gram: Vec<f64>,
    rhs: Vec<f64>,
    u: Vec<[f64; 2]>,
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

impl Polisher {
    /// Try to replace `u` (clarabel's answer) by the exact optimum of
    /// `min sum |u_k - u_hat_k|^2 s.t. rows`, given clarabel's slacks `s`
    /// and multipliers `z` (one per row). Returns whether it did.
    ///
    /// If the first guess fails the KKT check, a few active-set steps follow:
    /// rows with negative multipliers leave `S`, violated rows join it.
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
            if !self.solve_set(u_hat, rows, z) {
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
                // Rows in the set hold with equality unless the factorisation
                // dropped one as dependent and the system is inconsistent.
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
    fn solve_set(&mut self, u_hat: &[[f64; 2]], rows: &[Row], z: &[f64]) -> bool {
        let n = u_hat.len();
        // Components of robots linked by rows in the set.
        self.parent.clear();
        self.parent.extend(0..n);
        for (r, row) in rows.iter().enumerate() {
            if let (true, Some(j)) = (self.in_set[r], row.j) {
                let (a, b) = (find(&mut self.parent, row.i), find(&mut self.parent, j));
                self.parent[a] = b;
            }
        }
        self.u.clear();
        self.u.extend_from_slice(u_hat);
        self.lambda.clear();
        self.lambda.resize(rows.len(), 0.0);
        let mut keyed = std::mem::take(&mut self.keyed);
        keyed.clear();
        for (r, row) in rows.iter().enumerate() {
            if self.in_set[r] {
                keyed.push((find(&mut self.parent, row.i), r));
            }
        }
        // By component, then by falling multiplier: if rows are dependent
        // (an over-braced contact graph), the least loaded ones are dropped.
        keyed.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(z[b.1].total_cmp(&z[a.1])));
        let mut ok = true;
        let mut set = std::mem::take(&mut self.set);
        for comp in keyed.chunk_by(|a, b| a.0 == b.0) {
            set.clear();
            set.extend(comp.iter().map(|&(_, r)| r));
            ok = self.solve_component(u_hat, rows, &set);
            if !ok {
                break;
            }
        }
        self.set = set;
        self.keyed = keyed;
        ok
    }

    /// `u -= A_S^T lambda` for one component `S`; false on non-finite data.
    fn solve_component(&mut self, u_hat: &[[f64; 2]], rows: &[Row], set: &[usize]) -> bool {
        let m = set.len();
        self.gram.clear();
        self.gram.resize(m * m, 0.0);
        self.rhs.clear();
        for (p, &rp) in set.iter().enumerate() {
            let a = &rows[rp];
            for (q, &rq) in set.iter().enumerate().take(p + 1) {
                let g = gram_entry(a, &rows[rq]);
                self.gram[p * m + q] = g;
                self.gram[q * m + p] = g;
            }
            self.rhs.push(a.excess(u_hat));
        }
        if !cholesky_solve(&mut self.gram, &mut self.rhs, m, &mut self.dropped) {
            return false;
        }
        for (p, &r) in set.iter().enumerate() {
            let (row, lambda) = (&rows[r], self.rhs[p]);
            self.lambda[r] = lambda;
            let ui = &mut self.u[row.i];
            ui[0] -= lambda * row.a_i[0];
            ui[1] -= lambda * row.a_i[1];
            if let Some(j) = row.j {
                let uj = &mut self.u[j];
                uj[0] -= lambda * row.a_j[0];
                uj[1] -= lambda * row.a_j[1];
            }
        }
        true
    }
}

/// `a_p^T a_q` over the robots both rows touch.
fn gram_entry(p: &Row, q: &Row) -> f64 {
    let blocks = |r: &Row| [(Some(r.i), r.a_i), (r.j, r.a_j)];
    let mut g = 0.0;
    for (ip, ap) in blocks(p) {
        for (iq, aq) in blocks(q) {
            if ip.is_some() && ip == iq {
                g += dot(ap, aq);
            }
        }
    }
    g
}

/// Solve `G x = b` in place (`b` becomes `x`) for symmetric positive
/// semidefinite `G` (row-major `m x m`, lower triangle overwritten by the
/// factor). A row whose pivot vanishes depends on earlier ones: it is
/// dropped (its `x` is 0), which leaves the affine set unchanged when the
/// system is consistent; the caller's KKT check catches it when it is not.
/// False for a non-finite pivot.
fn cholesky_solve(g: &mut [f64], b: &mut [f64], m: usize, dropped: &mut Vec<bool>) -> bool {
    dropped.clear();
    dropped.resize(m, false);
    let scale = (0..m).map(|k| g[k * m + k]).fold(0.0, f64::max);
    for k in 0..m {
        let mut d = g[k * m + k];
        for p in 0..k {
            d -= g[k * m + p] * g[k * m + p];
        }
        if !d.is_finite() {
            return false;
        }
        if d <= 1e-14 * scale {
            dropped[k] = true;
            for i in k..m {
                g[i * m + k] = 0.0;
            }
            continue;
        }
        let d = d.sqrt();
        g[k * m + k] = d;
        for i in k + 1..m {
            let mut v = g[i * m + k];
            for p in 0..k {
                v -= g[i * m + p] * g[k * m + p];
            }
            g[i * m + k] = v / d;
        }
    }
    for i in 0..m {
        if dropped[i] {
            b[i] = 0.0;
            continue;
        }
        let mut v = b[i];
        for p in 0..i {
            v -= g[i * m + p] * b[p];
        }
        b[i] = v / g[i * m + i];
    }
    for i in (0..m).rev() {
        if dropped[i] {
            continue;
        }
        let mut v = b[i];
        for p in i + 1..m {
            v -= g[p * m + i] * b[p];
        }
        b[i] = v / g[i * m + i];
    }
    true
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
            (u[0][0] - 0.05).abs() < 1e-15 && u[0][1].abs() < 1e-15,
            "{u:?}"
        );
        assert!((u[1][0] + 0.05).abs() < 1e-15);
    }

    #[test]
    fn corrects_a_wrong_active_set_and_drops_dependent_rows() {
        // Claiming x <= 1 active for u_hat = (0, 0) needs lambda < 0: the
        // active-set step drops it and lands on u_hat.
        let rows = [row(0, [1.0, 0.0], None, 1.0)];
        let mut u = [[0.5, 0.0]];
        assert!(Polisher::default().polish(&[[0.0, 0.0]], &rows, &[0.0], &[1.0], &mut u));
        assert_eq!(u, [[0.0, 0.0]]);
        // Dependent active rows (the same row twice): one is dropped.
        let rows = [
            row(0, [1.0, 0.0], None, -1.0),
            row(0, [1.0, 0.0], None, -1.0),
        ];
        let mut u = [[-0.9, 0.0]];
        assert!(Polisher::default().polish(&[[0.0, 0.0]], &rows, &[0.0; 2], &[1.0; 2], &mut u));
        assert_eq!(u, [[-1.0, 0.0]]);
    }
}
