//! Sparse `L D L^T` of a symmetric positive definite matrix of 2 x 2
//! blocks (one block row and column per robot), for the normal matrix.
//!
//! The same up-looking algorithm as `crate::ldl` (Davis's LDL), on blocks:
//! with `y` the block column `k` of the upper triangle, for each `i` in the
//! reach of row `k` (the elimination tree walked up from the column's
//! pattern, in ascending order) `y_j -= L_ji y_i` over column `i` of `L`
//! so far, then `L_ki = y_i^T D_i^{-1}` and `D_k -= y_i^T D_i^{-1} y_i`.
//! `D_k` is a 2 x 2 block, inverted explicitly; the factorisation is
//! refused when one's smaller eigenvalue falls below a given floor (for
//! `K >= I` each is `>= I` in exact arithmetic: rounding has taken over).
//! Working on blocks makes one index load serve 8 multiply-adds: about
//! three times faster than the scalar factorisation of the same matrix.
//! The symbolic part (`analyse`) runs once per pattern: the elimination
//! tree, the column pointers and row indices of `L`, and the pattern of
//! each row of `L` (the reach) in the order the numeric part visits it, so
//! that the numeric part (`factor`, once per iteration) only follows fixed
//! index lists.

use crate::ldl::push_reach;

const NONE: usize = usize::MAX;

/// A 2 x 2 block, row-major: `[a00, a01, a10, a11]`.
pub(super) type Block = [f64; 4];

/// `a b`.
#[inline]
fn mul(a: &Block, b: &Block) -> Block {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

/// `a^T b`.
#[inline]
fn tmul(a: &Block, b: &Block) -> Block {
    [
        a[0] * b[0] + a[2] * b[2],
        a[0] * b[1] + a[2] * b[3],
        a[1] * b[0] + a[3] * b[2],
        a[1] * b[1] + a[3] * b[3],
    ]
}

/// The factor and its reusable buffers.
#[derive(Clone, Debug, Default)]
pub(super) struct BlockLdl {
    n: usize,
    parent: Vec<usize>,
    lp: Vec<usize>,
    li: Vec<usize>,
    lx: Vec<Block>,
    dinv: Vec<Block>,
    flag: Vec<usize>,
    pattern: Vec<usize>,
    /// Row `k`'s pattern in `L` (its reach, in the order the up-looking
    /// solve visits it): `reach[reach_ptr[k]..reach_ptr[k + 1]]`.
    reach_ptr: Vec<usize>,
    reach: Vec<usize>,
    y: Vec<Block>,
    fill: Vec<usize>,
}

impl BlockLdl {
    /// Elimination tree and column pointers of `L` for the `n x n` block
    /// pattern whose upper triangle is the CSC `colptr/rowval` (block rows
    /// ascending, the diagonal last in each column).
    pub(super) fn analyse(&mut self, n: usize, colptr: &[usize], rowval: &[usize]) {
        self.n = n;
        self.parent.clear();
        self.parent.resize(n, NONE);
        let mut lnz = vec![0usize; n];
        self.flag.clear();
        self.flag.resize(n, NONE);
        for k in 0..n {
            self.flag[k] = k;
            for &row in &rowval[colptr[k]..colptr[k + 1]] {
                let mut i = row;
                while i < k && self.flag[i] != k {
                    if self.parent[i] == NONE {
                        self.parent[i] = k;
                    }
                    lnz[i] += 1;
                    self.flag[i] = k;
                    i = self.parent[i];
                }
            }
        }
        self.lp.clear();
        self.lp.push(0);
        for (k, &c) in lnz.iter().enumerate() {
            let next = self.lp[k] + c;
            self.lp.push(next);
        }
        let nnz = self.lp[n];
        self.li.clear();
        self.li.resize(nnz, 0);
        self.lx.clear();
        self.lx.resize(nnz, [0.0; 4]);
        self.dinv.clear();
        self.dinv.resize(n, [0.0; 4]);
        self.y.clear();
        self.y.resize(n, [0.0; 4]);
        self.pattern.clear();
        self.pattern.resize(n, 0);
        // The pattern of each row of L (the reach of column k of the upper
        // triangle in the elimination tree, in topological order) and the
        // row indices of L's columns, fixed by the pattern: the numeric
        // part only follows them.
        self.reach_ptr.clear();
        self.reach.clear();
        self.reach_ptr.push(0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.lp[..n]);
        self.flag.fill(NONE);
        for k in 0..n {
            let mut top = n;
            self.flag[k] = k;
            for &row in &rowval[colptr[k]..colptr[k + 1]] {
                top = push_reach(row, k, &self.parent, &mut self.flag, &mut self.pattern, top);
            }
            for &i in &self.pattern[top..n] {
                self.li[self.fill[i]] = k;
                self.fill[i] += 1;
            }
            self.reach.extend_from_slice(&self.pattern[top..n]);
            self.reach_ptr.push(self.reach.len());
        }
    }

    /// Factor new values `nzval` on the pattern given to [`Self::analyse`].
    /// Returns `false` if the smaller eigenvalue of a pivot block is below
    /// `min_pivot` (for `K >= I` every pivot block is `>= I` in exact
    /// arithmetic).
    pub(super) fn factor(
        &mut self,
        colptr: &[usize],
        rowval: &[usize],
        nzval: &[Block],
        min_pivot: f64,
    ) -> bool {
        let n = self.n;
        self.fill.clear();
        self.fill.extend_from_slice(&self.lp[..n]);
        for k in 0..n {
            let mut d = [0.0; 4];
            for p in colptr[k]..colptr[k + 1] {
                let i = rowval[p];
                if i == k {
                    d = nzval[p];
                } else {
                    self.y[i] = nzval[p];
                }
            }
            for &i in &self.reach[self.reach_ptr[k]..self.reach_ptr[k + 1]] {
                let yi = std::mem::replace(&mut self.y[i], [0.0; 4]);
                let (start, end) = (self.lp[i], self.fill[i]);
                // y_j -= L_ji y_i over column i so far, as two rows of
                // two: (y_j0, y_j1) -= l0 (y_i0, y_i1) + l1 (y_i2, y_i3),
                // (y_j2, y_j3) -= l2 (y_i0, y_i1) + l3 (y_i2, y_i3).
                for (l, &j) in self.lx[start..end].iter().zip(&self.li[start..end]) {
                    let yj = &mut self.y[j];
                    yj[0] -= l[0] * yi[0] + l[1] * yi[2];
                    yj[1] -= l[0] * yi[1] + l[1] * yi[3];
                    yj[2] -= l[2] * yi[0] + l[3] * yi[2];
                    yj[3] -= l[2] * yi[1] + l[3] * yi[3];
                }
                // L_ki = y_i^T D_i^{-1}; D_k -= L_ki y_i.
                let l = tmul(&yi, &self.dinv[i]);
                let s = mul(&l, &yi);
                for (dk, sk) in d.iter_mut().zip(s) {
                    *dk -= sk;
                }
                self.lx[end] = l;
                self.fill[i] = end + 1;
            }
            // Symmetrise, then invert the 2 x 2 pivot through its own
            // L D L^T (as the scalar factorisation would: the determinant
            // cancels badly when the block's eigenvalues are far apart).
            let off = 0.5 * (d[1] + d[2]);
            if !(d[0] >= min_pivot && d[0].is_finite()) {
                return false;
            }
            let l = off / d[0];
            let e = d[3] - l * off;
            if !(e >= min_pivot && e.is_finite()) {
                return false;
            }
            let (ie, le) = (1.0 / e, l / e);
            self.dinv[k] = [1.0 / d[0] + l * le, -le, -le, ie];
        }
        true
    }

    /// Solve `L D L^T x = b` in place (`x[k]` the two unknowns of block `k`).
    pub(super) fn solve(&self, x: &mut [[f64; 2]]) {
        let n = self.n;
        for k in 0..n {
            let xk = x[k];
            if xk != [0.0; 2] {
                for p in self.lp[k]..self.lp[k + 1] {
                    let l = &self.lx[p];
                    let xj = &mut x[self.li[p]];
                    xj[0] -= l[0] * xk[0] + l[1] * xk[1];
                    xj[1] -= l[2] * xk[0] + l[3] * xk[1];
                }
            }
        }
        for (v, d) in x[..n].iter_mut().zip(&self.dinv) {
            *v = [d[0] * v[0] + d[1] * v[1], d[2] * v[0] + d[3] * v[1]];
        }
        for k in (0..n).rev() {
            let mut s = x[k];
            for p in self.lp[k]..self.lp[k + 1] {
                let l = &self.lx[p];
                let xj = x[self.li[p]];
                // L_jk^T x_j.
                s[0] -= l[0] * xj[0] + l[2] * xj[1];
                s[1] -= l[1] * xj[0] + l[3] * xj[1];
            }
            x[k] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_block_system() {
        // Blocks: K00 = [4 1; 1 3], K11 = [5 0; 0 2], K01 = [1 0; 0.5 1].
        let (k00, k11, k01) = (
            [4.0, 1.0, 1.0, 3.0],
            [5.0, 0.0, 0.0, 2.0],
            [1.0, 0.0, 0.5, 1.0],
        );
        let colptr = [0, 1, 3];
        let rowval = [0, 0, 1];
        let nzval = [k00, k01, k11];
        let mut f = BlockLdl::default();
        f.analyse(2, &colptr, &rowval);
        assert!(f.factor(&colptr, &rowval, &nzval, 1e-3));
        let x_true = [[1.0, -2.0], [0.5, 3.0]];
        // b = K x, K = [K00 K01; K01^T K11].
        let mv = |a: &Block, x: [f64; 2]| [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]];
        let tv = |a: &Block, x: [f64; 2]| [a[0] * x[0] + a[2] * x[1], a[1] * x[0] + a[3] * x[1]];
        let (a, b) = (mv(&k00, x_true[0]), mv(&k01, x_true[1]));
        let (c, d) = (tv(&k01, x_true[0]), mv(&k11, x_true[1]));
        let mut x = [[a[0] + b[0], a[1] + b[1]], [c[0] + d[0], c[1] + d[1]]];
        f.solve(&mut x);
        for (p, q) in x.iter().zip(&x_true) {
            assert!(
                (p[0] - q[0]).abs() < 1e-14 && (p[1] - q[1]).abs() < 1e-14,
                "{x:?}"
            );
        }
    }

    /// A pseudo-random SPD block matrix on a sparse pattern (a ring plus
    /// chords, so that elimination fills in), factored twice with
    /// different values on one analysis and checked against a dense
    /// Gaussian elimination.
    #[test]
    fn refactoring_one_analysis_matches_a_dense_solve() {
        let n = 30;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        // Upper-triangle pattern by column: (i, k), i < k.
        let mut pairs: Vec<(usize, usize)> = (1..n).map(|k| (k - 1, k)).collect();
        pairs.extend([(0, n - 1), (3, 17), (5, 22), (9, 28), (12, 19), (2, 26)]);
        pairs.sort_by_key(|&(i, k)| (k, i));
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        for k in 0..n {
            rowval.extend(pairs.iter().filter(|p| p.1 == k).map(|p| p.0));
            rowval.push(k);
            colptr.push(rowval.len());
        }
        let mut f = BlockLdl::default();
        f.analyse(n, &colptr, &rowval);
        for _ in 0..2 {
            // Off-diagonal blocks at random; diagonal blocks dominant.
            let mut nzval = vec![[0.0; 4]; rowval.len()];
            let mut dense = vec![vec![0.0; 2 * n]; 2 * n];
            for k in 0..n {
                for p in colptr[k]..colptr[k + 1] {
                    let i = rowval[p];
                    let b = if i == k {
                        let o = next();
                        [8.0 + next(), o, o, 8.0 + next()]
                    } else {
                        [next(), next(), next(), next()]
                    };
                    nzval[p] = b;
                    for (r, c, v) in [(0, 0, b[0]), (0, 1, b[1]), (1, 0, b[2]), (1, 1, b[3])] {
                        dense[2 * i + r][2 * k + c] = v;
                        dense[2 * k + c][2 * i + r] = v;
                    }
                }
            }
            assert!(f.factor(&colptr, &rowval, &nzval, 1e-3));
            let b: Vec<f64> = (0..2 * n).map(|_| next()).collect();
            let mut x: Vec<[f64; 2]> = (0..n).map(|k| [b[2 * k], b[2 * k + 1]]).collect();
            f.solve(&mut x);
            // Dense: Gaussian elimination without pivoting (SPD).
            let mut a = dense.clone();
            let mut y = b.clone();
            for c in 0..2 * n {
                for r in c + 1..2 * n {
                    let m = a[r][c] / a[c][c];
                    let pivot_row = a[c].clone();
                    for (x, p) in a[r][c..].iter_mut().zip(&pivot_row[c..]) {
                        *x -= m * p;
                    }
                    y[r] -= m * y[c];
                }
            }
            for c in (0..2 * n).rev() {
                let s: f64 = (c + 1..2 * n).map(|q| a[c][q] * y[q]).sum();
                y[c] = (y[c] - s) / a[c][c];
            }
            for k in 0..n {
                for r in 0..2 {
                    assert!((x[k][r] - y[2 * k + r]).abs() < 1e-12, "{k} {r}");
                }
            }
        }
    }

    #[test]
    fn an_indefinite_pivot_is_refused() {
        let mut f = BlockLdl::default();
        f.analyse(1, &[0, 1], &[0]);
        assert!(!f.factor(&[0, 1], &[0], &[[1.0, 2.0, 2.0, 1.0]], 1e-3));
    }
}
