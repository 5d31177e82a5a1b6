//! Linear algebra of the active-set solver: solves over `P` with a base
//! factorisation and a bordered Schur complement.
//!
//! `G = A_P A_P^T` is sparse: rows couple only when they share a robot. A
//! base set `P0` is factored once (`crate::ldl`, robots in nested-dissection
//! order); pivots then border it. For added rows `A` and removed rows `R`,
//! the solve over `P = P0 - R + A` is
//!
//! ```text
//! [ G0     G0A   E_R ] [ x ]   [ r0 ]
//! [ G0A^T  GAA   0   ] [ y ] = [ rA ],   E_R^T x = 0,
//! [ E_R^T  0     0   ] [ w ]   [ 0  ]
//! ```
//!
//! by block elimination: with `V = G0^{-1} [G0A E_R]` (one sparse solve per
//! border row, when it joins), the Schur complement
//! `M = [GAA 0; 0 0] - [G0A E_R]^T V` (dense, at most [`MAX_BORDER`] rows)
//! gives `[y; w] = M^{-1} ([rA; 0] - [G0A E_R]^T t)` and `x = t - V [y; w]`,
//! `t = G0^{-1} r0`. The right side of the multipliers, `r = A u_hat - b`, is
//! fixed, so `t0 = G0^{-1} r0` is solved once per base; a pivot costs one
//! sparse solve, a dense `M` solve and `x = t0 - V [y; w]`. When the border
//! passes [`MAX_BORDER`] rows, `P` becomes the new base. A base pivot below
//! `PIVOT_EPS` marks a dependent row: it leaves `P` (`crate::ldl` drops it).

use super::{ActiveSetQp, GiveUp, NONE, PIVOT_EPS, State};
use crate::rows::dot;

/// Border rows before the base is refactored.
const MAX_BORDER: usize = 48;
const STRIDE: usize = MAX_BORDER + 1;

/// The base and the border.
#[derive(Clone, Debug, Default)]
pub(super) struct Border {
    /// Base rows in elimination order, and each row's position (or NONE).
    base: Vec<usize>,
    pos0: Vec<usize>,
    /// Base rows per robot: `(position, block of a)`.
    inc_start: Vec<usize>,
    inc: Vec<(usize, [f64; 2])>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    acc: Vec<f64>,
    mark: Vec<usize>,
    touched: Vec<usize>,
    key_start: Vec<usize>,
    /// `G0^{-1} r0`.
    t0: Vec<f64>,
    /// Border rows, each row's place among them, `V` (row-major by border
    /// row), and the inverse of the Schur complement `M` (stride
    /// [`STRIDE`]), kept up to date as rows join and leave the border.
    changes: Vec<usize>,
    change_of: Vec<usize>,
    v: Vec<f64>,
    minv: Vec<f64>,
    w: Vec<f64>,
    q: Vec<f64>,
    yw: Vec<f64>,
    x: Vec<f64>,
    col: Vec<f64>,
    /// The last candidate's `G0^{-1}` column, for adding it.
    v_new: Vec<f64>,
    nz: Vec<usize>,
}

impl Border {
    pub(super) fn reset(&mut self, m: usize) {
        self.base.clear();
        self.pos0.clear();
        self.pos0.resize(m, NONE);
        self.changes.clear();
        self.change_of.clear();
        self.change_of.resize(m, NONE);
        self.v.clear();
        self.minv.clear();
        self.minv.resize(STRIDE * STRIDE, 0.0);
    }
}

impl ActiveSetQp {
    /// `G_{r s}`: the coupling of two rows through the robots they share.
    fn coupling(&self, r: usize, s: usize) -> f64 {
        let (a, b) = (&self.rows[r], &self.rows[s]);
        let mut g = 0.0;
        for (p, ap) in blocks(a) {
            for (q, bq) in blocks(b) {
                if p == q {
                    g += dot(ap, bq);
                }
            }
        }
        g
    }

    /// `sum_t G_{r, base_t} v_t` over the base rows sharing a robot with `r`.
    fn col_dot(&self, r: usize, v: &[f64]) -> f64 {
        let b = &self.border;
        let mut s = 0.0;
        for (robot, a) in blocks(&self.rows[r]) {
            for &(t, a2) in &b.inc[b.inc_start[robot]..b.inc_start[robot + 1]] {
                s += dot(a, a2) * v[t];
            }
        }
        s
    }

    /// Make `P` the base and factor it; dependent rows leave `P`.
    pub(super) fn refactor(&mut self) -> Result<(), GiveUp> {
        self.factorizations += 1;
        let b = &mut self.border;
        for &k in &b.changes {
            b.change_of[k] = NONE;
            self.state[k] = State::Out;
        }
        b.changes.clear();
        b.v.clear();
        for &r in &b.base {
            b.pos0[r] = NONE;
            self.state[r] = State::Out;
        }
        // P in elimination order: by the later-ranked robot of each row.
        let keys = if self.rank.is_empty() { 1 } else { self.nv };
        b.key_start.clear();
        b.key_start.resize(keys + 1, 0);
        for &r in &self.p_list {
            b.key_start[row_key(&self.rows, &self.rank, r) + 1] += 1;
        }
        for k in 0..keys {
            b.key_start[k + 1] += b.key_start[k];
        }
        b.base.clear();
        b.base.resize(self.p_list.len(), 0);
        for &r in &self.p_list {
            let k = row_key(&self.rows, &self.rank, r);
            b.base[b.key_start[k]] = r;
            b.key_start[k] += 1;
        }
        for (t, &r) in b.base.iter().enumerate() {
            b.pos0[r] = t;
            self.state[r] = State::Base;
        }
        self.assemble();
        let b = &mut self.border;
        let k0 = b.base.len();
        let dropped = self
            .ldl
            .factor(k0, &b.colptr, &b.rowval, &b.nzval, PIVOT_EPS);
        if dropped > 0 {
            for t in 0..k0 {
                if self.ldl.is_dropped(t) {
                    let r = self.border.base[t];
                    self.state[r] = State::Out;
                    self.lambda[r] = 0.0;
                    self.p_erase(r);
                }
            }
        }
        let b = &mut self.border;
        b.t0.clear();
        b.t0.extend(b.base.iter().map(|&r| self.rhs[r]));
        self.ldl.solve(&mut b.t0);
        Ok(())
    }

    /// Incidence of the base rows per robot, and the upper triangle of
    /// `G0` in CSC (rows ascending per column).
    fn assemble(&mut self) {
        let b = &mut self.border;
        let k = b.base.len();
        let nv = self.nv;
        b.inc_start.clear();
        b.inc_start.resize(nv + 1, 0);
        for &r in &b.base {
            for (robot, _) in blocks(&self.rows[r]) {
                b.inc_start[robot + 1] += 1;
            }
        }
        for v in 0..nv {
            b.inc_start[v + 1] += b.inc_start[v];
        }
        b.inc.clear();
        b.inc.resize(b.inc_start[nv], (0, [0.0; 2]));
        b.touched.clear();
        b.touched.extend_from_slice(&b.inc_start[..nv]);
        for (t, &r) in b.base.iter().enumerate() {
            for (robot, a) in blocks(&self.rows[r]) {
                b.inc[b.touched[robot]] = (t, a);
                b.touched[robot] += 1;
            }
        }
        b.acc.clear();
        b.acc.resize(k, 0.0);
        b.mark.clear();
        b.mark.resize(k, NONE);
        b.colptr.clear();
        b.rowval.clear();
        b.nzval.clear();
        b.colptr.push(0);
        for s in 0..k {
            let row = self.rows[b.base[s]];
            b.touched.clear();
            for (robot, a) in blocks(&row) {
                for &(t, a2) in &b.inc[b.inc_start[robot]..b.inc_start[robot + 1]] {
                    if t <= s {
                        if b.mark[t] != s {
                            b.mark[t] = s;
                            b.acc[t] = 0.0;
                            b.touched.push(t);
                        }
                        b.acc[t] += dot(a, a2);
                    }
                }
            }
            b.touched.sort_unstable();
            for &t in &b.touched {
                b.rowval.push(t);
                b.nzval.push(b.acc[t]);
            }
            b.colptr.push(b.rowval.len());
        }
    }

    /// `G0^{-1}` times row `r`'s couplings with the base, into `v_new`.
    fn base_column_solve(&mut self, r: usize) {
        let k0 = self.border.base.len();
        let mut col = std::mem::take(&mut self.border.col);
        col.clear();
        col.resize(k0, 0.0);
        let b = &mut self.border;
        b.nz.clear();
        for (robot, a) in blocks(&self.rows[r]) {
            for &(t, a2) in &b.inc[b.inc_start[robot]..b.inc_start[robot + 1]] {
                col[t] += dot(a, a2);
                b.nz.push(t);
            }
        }
        self.ldl.solve_sparse(&mut col, &self.border.nz);
        self.border.col = std::mem::replace(&mut self.border.v_new, col);
    }

    /// Candidate row `r` (not in `P`): its pivot `g_rr - G_{P r}^T G_PP^{-1}
    /// G_{P r}` against `P`, and (when `want_c`) in `c` its combination
    /// coefficients over `P`, `G_PP c = G_{P r}`. `v_new` keeps its base column.
    pub(super) fn candidate(&mut self, r: usize, want_c: bool) -> Result<f64, GiveUp> {
        let removed = self.state[r] == State::Removed;
        if removed {
            // A base row's column of G0, solved with G0: a unit vector.
            let b = &mut self.border;
            b.v_new.clear();
            b.v_new.resize(b.base.len(), 0.0);
            b.v_new[b.pos0[r]] = 1.0;
        } else {
            self.base_column_solve(r);
        }
        let t = std::mem::take(&mut self.border.v_new);
        self.border_rhs(&t, |s, k| s.coupling(r, k));
        self.border_solve();
        let pivot = if removed || want_c {
            self.base_part(&t);
            let mut proj = self.col_dot(r, &self.border.x);
            let b = &self.border;
            for (ci, &k) in b.changes.iter().enumerate() {
                if self.state[k] == State::Added {
                    proj += self.coupling(r, k) * b.yw[ci];
                }
            }
            self.rows[r].norm2() - proj
        } else {
            // The Schur complement of r against G0, less the border's share.
            let d0 = self.rows[r].norm2() - self.col_dot(r, &t);
            let b = &self.border;
            d0 - b.q.iter().zip(&b.yw).map(|(q, y)| q * y).sum::<f64>()
        };
        self.border.v_new = t;
        if want_c {
            for &k in &self.p_list {
                self.c[k] = 0.0;
            }
            let b = &self.border;
            for (t, &k) in b.base.iter().enumerate() {
                if self.state[k] == State::Base {
                    self.c[k] = b.x[t];
                }
            }
            for (ci, &k) in b.changes.iter().enumerate() {
                if self.state[k] == State::Added {
                    self.c[k] = b.yw[ci];
                }
            }
        }
        if pivot.is_finite() {
            Ok(pivot)
        } else {
            Err(GiveUp::Numerical)
        }
    }

    /// The border's right side `q` for `t = G0^{-1} r0` and the added rows'
    /// right sides `rhs_of(k)`.
    fn border_rhs(&mut self, t: &[f64], rhs_of: impl Fn(&Self, usize) -> f64) {
        let mut q = std::mem::take(&mut self.border.q);
        q.clear();
        for &k in &self.border.changes {
            q.push(match self.state[k] {
                State::Added => rhs_of(self, k) - self.col_dot(k, t),
                _ => -t[self.border.pos0[k]],
            });
        }
        self.border.q = q;
    }

    /// `yw = M^{-1} q`.
    fn border_solve(&mut self) {
        let b = &mut self.border;
        let s = b.changes.len();
        b.yw.clear();
        for i in 0..s {
            let row = &b.minv[i * STRIDE..i * STRIDE + s];
            b.yw.push(row.iter().zip(&b.q).map(|(m, q)| m * q).sum());
        }
    }

    /// `x = t - V yw`: the base part of the solve.
    fn base_part(&mut self, t: &[f64]) {
        let b = &mut self.border;
        let k0 = b.base.len();
        b.x.clear();
        b.x.extend_from_slice(&t[..k0]);
        for (ci, &w) in b.yw.iter().enumerate() {
            if w != 0.0 {
                let v = &b.v[ci * k0..(ci + 1) * k0];
                for (x, vv) in b.x.iter_mut().zip(v) {
                    *x -= w * vv;
                }
            }
        }
    }

    /// The multipliers of the optimum over `P`, into `z`.
    pub(super) fn solve_z(&mut self) -> Result<(), GiveUp> {
        let t0 = std::mem::take(&mut self.border.t0);
        self.border_rhs(&t0, |s, k| s.rhs[k]);
        self.border_solve();
        self.base_part(&t0);
        self.border.t0 = t0;
        let b = &self.border;
        for (t, &r) in b.base.iter().enumerate() {
            if self.state[r] == State::Base {
                self.z[r] = b.x[t];
            }
        }
        for (ci, &k) in b.changes.iter().enumerate() {
            if self.state[k] == State::Added {
                self.z[k] = b.yw[ci];
            }
        }
        if b.x.iter().chain(&b.yw).all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(GiveUp::Numerical)
        }
    }

    /// One step of iterative refinement of `lambda` over `P`: the residual
    /// of `G_PP lambda = A_P u_hat - b_P` is `A_P u - b_P = -slack_P`.
    pub(super) fn refine(&mut self) -> Result<(), GiveUp> {
        let mut t = std::mem::take(&mut self.border.col);
        t.clear();
        t.extend(self.border.base.iter().map(|&r| {
            if self.state[r] == State::Base {
                -self.slack[r]
            } else {
                0.0
            }
        }));
        self.ldl.solve(&mut t);
        self.border_rhs(&t, |s, k| -s.slack[k]);
        self.border_solve();
        self.base_part(&t);
        self.border.col = t;
        let b = &self.border;
        for (t, &r) in b.base.iter().enumerate() {
            if self.state[r] == State::Base {
                self.lambda[r] += b.x[t];
            }
        }
        for (ci, &k) in b.changes.iter().enumerate() {
            if self.state[k] == State::Added {
                self.lambda[k] += b.yw[ci];
            }
        }
        if self.lambda.iter().all(|l| l.is_finite()) {
            Ok(())
        } else {
            Err(GiveUp::Numerical)
        }
    }

    /// Take row `r` into `P` (`v_new` from [`Self::candidate`]).
    pub(super) fn add(&mut self, r: usize) -> Result<(), GiveUp> {
        let mut ok = true;
        match self.state[r] {
            State::Removed => {
                ok = self.drop_change(r);
                self.state[r] = State::Base;
            }
            State::Out => {
                self.state[r] = State::Added;
                let v = std::mem::take(&mut self.border.v_new);
                let diag = self.rows[r].norm2() - self.col_dot(r, &v);
                ok = self.push_change(r, &v, diag);
                self.border.v_new = v;
            }
            _ => {}
        }
        self.p_insert(r);
        if !ok || self.border.changes.len() >= MAX_BORDER {
            self.refactor()?;
        }
        Ok(())
    }

    /// Take row `r` out of `P` (its multiplier is already 0).
    pub(super) fn remove(&mut self, r: usize) -> Result<(), GiveUp> {
        self.lambda[r] = 0.0;
        self.p_erase(r);
        let mut ok = true;
        match self.state[r] {
            State::Added => {
                ok = self.drop_change(r);
                self.state[r] = State::Out;
            }
            State::Base => {
                self.state[r] = State::Removed;
                let t = self.border.pos0[r];
                let mut e = std::mem::take(&mut self.border.col);
                e.clear();
                e.resize(self.border.base.len(), 0.0);
                e[t] = 1.0;
                self.ldl.solve_sparse(&mut e, &[t]);
                let diag = -e[t];
                ok = self.push_change(r, &e, diag);
                self.border.col = e;
            }
            _ => {}
        }
        if !ok || self.border.changes.len() >= MAX_BORDER {
            self.refactor()?;
        }
        Ok(())
    }

    /// Append a border row for `r` (its state already set) with base column
    /// solve `v` and Schur diagonal against `G0` `diag`; updates `M^{-1}` by
    /// the bordering formula. `false` if its pivot is too small to trust
    /// (the caller refactors).
    fn push_change(&mut self, r: usize, v: &[f64], diag: f64) -> bool {
        let s = self.border.changes.len();
        // m: the new row of M against the existing border rows.
        let mut m = std::mem::take(&mut self.border.q);
        m.clear();
        for ci in 0..s {
            let k = self.border.changes[ci];
            m.push(match self.state[k] {
                State::Added => {
                    let c = if self.state[r] == State::Added {
                        self.coupling(k, r)
                    } else {
                        0.0
                    };
                    c - self.col_dot(k, v)
                }
                _ => -v[self.border.pos0[k]],
            });
        }
        let b = &mut self.border;
        b.q = m;
        b.w.clear();
        for i in 0..s {
            let row = &b.minv[i * STRIDE..i * STRIDE + s];
            b.w.push(row.iter().zip(&b.q).map(|(a, q)| a * q).sum());
        }
        let sigma = diag - b.q.iter().zip(&b.w).map(|(q, w)| q * w).sum::<f64>();
        let k0 = b.base.len();
        b.changes.push(r);
        b.change_of[r] = s;
        b.v.truncate(s * k0);
        b.v.extend_from_slice(&v[..k0]);
        if !matches!(
            sigma.abs().partial_cmp(&(1e-13 * (1.0 + diag.abs()))),
            Some(std::cmp::Ordering::Greater)
        ) {
            return false;
        }
        for i in 0..s {
            for j in 0..s {
                b.minv[i * STRIDE + j] += b.w[i] * b.w[j] / sigma;
            }
            b.minv[i * STRIDE + s] = -b.w[i] / sigma;
            b.minv[s * STRIDE + i] = -b.w[i] / sigma;
        }
        b.minv[s * STRIDE + s] = 1.0 / sigma;
        true
    }

    /// Remove `r`'s border row (the last one moves into its place) and
    /// downdate `M^{-1}`. `false` if that is not trustworthy (refactor).
    fn drop_change(&mut self, r: usize) -> bool {
        let b = &mut self.border;
        let c = b.change_of[r];
        let last = b.changes.len() - 1;
        let k0 = b.base.len();
        // Swap c and last (rows and columns of M^{-1}, V, the lists).
        if c != last {
            let moved = b.changes[last];
            b.changes[c] = moved;
            b.change_of[moved] = c;
            for i in 0..k0 {
                b.v.swap(c * k0 + i, last * k0 + i);
            }
            for j in 0..=last {
                b.minv.swap(c * STRIDE + j, last * STRIDE + j);
            }
            for i in 0..=last {
                b.minv.swap(i * STRIDE + c, i * STRIDE + last);
            }
        }
        b.changes.pop();
        b.change_of[r] = NONE;
        b.v.truncate(last * k0);
        // M^{-1} of the rest: A - b b^T / e.
        let e = b.minv[last * STRIDE + last];
        if !matches!(
            e.abs().partial_cmp(&1e-300),
            Some(std::cmp::Ordering::Greater)
        ) || !e.is_finite()
        {
            return false;
        }
        for i in 0..last {
            let bi = b.minv[i * STRIDE + last];
            for j in 0..last {
                b.minv[i * STRIDE + j] -= bi * b.minv[last * STRIDE + j] / e;
            }
        }
        true
    }
}

/// Elimination key of row `r`: the rank of its later robot (0 without ranks).
fn row_key(rows: &[crate::rows::Row], rank: &[usize], r: usize) -> usize {
    if rank.is_empty() {
        return 0;
    }
    let row = &rows[r];
    let k = rank[row.i];
    row.j.map_or(k, |j| k.max(rank[j]))
}

/// The robots a row touches with its blocks.
fn blocks(row: &crate::rows::Row) -> impl Iterator<Item = (usize, [f64; 2])> {
    std::iter::once((row.i, row.a_i)).chain(row.j.map(|j| (j, row.a_j)))
}
