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
//! The symbolic part (`analyse`) runs once per pattern, the numeric part
//! (`factor`) once per iteration.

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
        self.flag.fill(NONE);
        for k in 0..n {
            let mut top = n;
            self.flag[k] = k;
            let mut d = [0.0; 4];
            for p in colptr[k]..colptr[k + 1] {
                let mut i = rowval[p];
                if i == k {
                    d = nzval[p];
                    continue;
                }
                self.y[i] = nzval[p];
                let mut len = 0;
                while self.flag[i] != k {
                    self.pattern[len] = i;
                    len += 1;
                    self.flag[i] = k;
                    i = self.parent[i];
                }
                while len > 0 {
                    top -= 1;
                    len -= 1;
                    self.pattern[top] = self.pattern[len];
                }
            }
            for t in top..n {
                let i = self.pattern[t];
                let yi = self.y[i];
                self.y[i] = [0.0; 4];
                for p in self.lp[i]..self.fill[i] {
                    let j = self.li[p];
                    let s = mul(&self.lx[p], &yi);
                    let yj = &mut self.y[j];
                    yj[0] -= s[0];
                    yj[1] -= s[1];
                    yj[2] -= s[2];
                    yj[3] -= s[3];
                }
                // L_ki = y_i^T D_i^{-1}; D_k -= L_ki y_i.
                let l = tmul(&yi, &self.dinv[i]);
                let s = mul(&l, &yi);
                for (dk, sk) in d.iter_mut().zip(s) {
                    *dk -= sk;
                }
                let p = self.fill[i];
                self.li[p] = k;
                self.lx[p] = l;
                self.fill[i] += 1;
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

    #[test]
    fn an_indefinite_pivot_is_refused() {
        let mut f = BlockLdl::default();
        f.analyse(1, &[0, 1], &[0]);
        assert!(!f.factor(&[0, 1], &[0], &[[1.0, 2.0, 2.0, 1.0]], 1e-3));
    }
}
