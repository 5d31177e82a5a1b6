//! The normal matrix `K = I + A^T W A` of the interior-point method over
//! the `2 n` velocity unknowns, its fixed pattern and its factorisation.
//!
//! Each robot owns a 2 x 2 diagonal block; a row coupling robots `i` and `j`
//! adds `w a_i a_i^T`, `w a_j a_j^T` to their diagonal blocks and
//! `w a_i a_j^T` to the off-diagonal block `(i, j)`. Single-robot rows (walls,
//! obstacles, speed and wheel limits) touch only a diagonal block. So the
//! pattern is that of the cluster's contact graph, whatever `W` is: it is
//! analysed once per solve (robots in the caller's nested-dissection order,
//! their two unknowns next to each other), and every iteration only
//! refills the values and refactors (`block_ldl`, 2 x 2 blocks). `K >= I`,
//! so every pivot block is `>= I`: one below [`MIN_PIVOT`] means rounding
//! has taken over, and the factorisation is refused.

use std::time::Instant;

use super::block_ldl::{Block, BlockLdl};
use crate::rows::Row;

const NONE: usize = usize::MAX;
/// Pivot blocks of `K >= I` are `>= I`; below this, rounding has taken over.
const MIN_PIVOT: f64 = 1e-9;

/// The pattern, the values and the factor of `K`.
#[derive(Clone, Debug, Default)]
pub(super) struct Normal {
    nv: usize,
    /// Position of each robot in the elimination order.
    pos: Vec<usize>,
    /// Upper triangle of `K` in 2 x 2 blocks, CSC by block column, the
    /// diagonal block last in each column.
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<Block>,
    /// Per row: index in `nzval` of its off-diagonal block (NONE for
    /// single-robot rows), and whether its robot `i` comes first in the order.
    off: Vec<(usize, bool)>,
    /// Robots before each robot (in order) that share a row with it.
    neighbours: Vec<Vec<usize>>,
    ldl: BlockLdl,
    x: Vec<[f64; 2]>,
    /// Seconds spent assembling and factoring (since last taken).
    pub(super) factor_s: f64,
    /// Seconds spent in triangular solves.
    pub(super) solve_s: f64,
}

impl Normal {
    /// The pattern of `K` for `nv` robots and `rows` (local robot indices),
    /// robots ordered by `rank` (empty: as given).
    pub(super) fn analyse(&mut self, nv: usize, rows: &[Row], rank: &[usize]) {
        self.nv = nv;
        self.pos.clear();
        if rank.len() == nv {
            self.pos.extend_from_slice(rank);
        } else {
            self.pos.extend(0..nv);
        }
        self.neighbours.resize_with(nv, Vec::new);
        for nb in &mut self.neighbours[..nv] {
            nb.clear();
        }
        for r in rows {
            if let Some(j) = r.j {
                let (p, q) = (self.pos[r.i], self.pos[j]);
                if p != q {
                    self.neighbours[p.max(q)].push(p.min(q));
                }
            }
        }
        self.colptr.clear();
        self.rowval.clear();
        self.colptr.push(0);
        for p in 0..nv {
            let nb = &mut self.neighbours[p];
            nb.sort_unstable();
            nb.dedup();
            self.rowval.extend_from_slice(nb);
            self.rowval.push(p);
            self.colptr.push(self.rowval.len());
        }
        self.nzval.clear();
        self.nzval.resize(self.rowval.len(), [0.0; 4]);
        self.off.clear();
        for r in rows {
            let entry = match r.j {
                Some(j) if self.pos[r.i] != self.pos[j] => {
                    let (p, q) = (self.pos[r.i], self.pos[j]);
                    let (hi, lo) = (p.max(q), p.min(q));
                    let k = self.neighbours[hi]
                        .binary_search(&lo)
                        .expect("the pattern holds every pair");
                    (self.colptr[hi] + k, p < q)
                }
                _ => (NONE, true),
            };
            self.off.push(entry);
        }
        self.ldl.analyse(nv, &self.colptr, &self.rowval);
        self.x.clear();
        self.x.resize(nv, [0.0; 2]);
    }

    /// Factor `K = I + sum_r w_r a_r a_r^T` over the rows given to
    /// [`Self::analyse`]. Returns `false` if a pivot is not positive definite.
    pub(super) fn factor(&mut self, rows: &[Row], w: &[f64]) -> bool {
        let t = Instant::now();
        self.nzval.fill([0.0; 4]);
        for p in 0..self.nv {
            self.nzval[self.colptr[p + 1] - 1] = [1.0, 0.0, 0.0, 1.0];
        }
        for (k, (r, &w)) in rows.iter().zip(w).enumerate() {
            if w == 0.0 {
                continue;
            }
            self.add_diagonal(r.i, r.a_i, w);
            if let Some(j) = r.j {
                self.add_diagonal(j, r.a_j, w);
                let (off, i_first) = self.off[k];
                if off != NONE {
                    let (lo, hi) = if i_first {
                        (r.a_i, r.a_j)
                    } else {
                        (r.a_j, r.a_i)
                    };
                    // Rows of the earlier robot, columns of the later: w lo hi^T.
                    let b = &mut self.nzval[off];
                    b[0] += w * lo[0] * hi[0];
                    b[1] += w * lo[0] * hi[1];
                    b[2] += w * lo[1] * hi[0];
                    b[3] += w * lo[1] * hi[1];
                }
            }
        }
        let ok = self
            .ldl
            .factor(&self.colptr, &self.rowval, &self.nzval, MIN_PIVOT);
        self.factor_s += t.elapsed().as_secs_f64();
        ok
    }

    #[inline]
    fn add_diagonal(&mut self, robot: usize, a: [f64; 2], w: f64) {
        let p = self.pos[robot];
        let d = &mut self.nzval[self.colptr[p + 1] - 1];
        let off = w * a[0] * a[1];
        d[0] += w * a[0] * a[0];
        d[1] += off;
        d[2] += off;
        d[3] += w * a[1] * a[1];
    }

    /// Solve `K x = rhs` in place (robot order).
    pub(super) fn solve(&mut self, rhs: &mut [[f64; 2]]) {
        let t = Instant::now();
        for (k, v) in rhs.iter().enumerate() {
            self.x[self.pos[k]] = *v;
        }
        self.ldl.solve(&mut self.x);
        for (k, v) in rhs.iter_mut().enumerate() {
            *v = self.x[self.pos[k]];
        }
        self.solve_s += t.elapsed().as_secs_f64();
    }
}
