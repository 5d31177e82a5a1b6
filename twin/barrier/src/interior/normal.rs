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

/// One row's terms of `K` for a unit weight: `a_i a_i^T` (upper triangle)
/// at `nzval[di]`, `a_j a_j^T` at `nzval[dj]` and the off-diagonal block
/// at `nzval[off]` (`NONE` for a single-robot row).
#[derive(Clone, Copy, Debug)]
struct Terms {
    di: usize,
    ii: [f64; 3],
    dj: usize,
    jj: [f64; 3],
    off: usize,
    ij: Block,
}

/// `d += w [p0 p1; p1 p2]`.
#[inline]
fn add_outer(d: &mut Block, p: [f64; 3], w: f64) {
    let off = w * p[1];
    d[0] += w * p[0];
    d[1] += off;
    d[2] += off;
    d[3] += w * p[2];
}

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
    /// Per row, its terms of `K` for a unit weight, where they go in
    /// `nzval` (found once per pattern: each factorisation only scales
    /// and adds them).
    terms: Vec<Terms>,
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
        self.terms.clear();
        for r in rows {
            let diagonal = |robot: usize| self.colptr[self.pos[robot] + 1] - 1;
            let outer = |a: [f64; 2]| [a[0] * a[0], a[0] * a[1], a[1] * a[1]];
            let mut t = Terms {
                di: diagonal(r.i),
                ii: outer(r.a_i),
                dj: NONE,
                jj: [0.0; 3],
                off: NONE,
                ij: [0.0; 4],
            };
            if let Some(j) = r.j {
                t.dj = diagonal(j);
                t.jj = outer(r.a_j);
                let (p, q) = (self.pos[r.i], self.pos[j]);
                if p != q {
                    let (hi, lo) = (p.max(q), p.min(q));
                    let k = self.neighbours[hi]
                        .binary_search(&lo)
                        .expect("the pattern holds every pair");
                    t.off = self.colptr[hi] + k;
                    // Rows of the earlier robot, columns of the later.
                    let (lo, hi) = if p < q {
                        (r.a_i, r.a_j)
                    } else {
                        (r.a_j, r.a_i)
                    };
                    t.ij = [lo[0] * hi[0], lo[0] * hi[1], lo[1] * hi[0], lo[1] * hi[1]];
                }
            }
            self.terms.push(t);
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
        debug_assert_eq!(rows.len(), self.terms.len());
        for (t, &w) in self.terms.iter().zip(w) {
            if w == 0.0 {
                continue;
            }
            add_outer(&mut self.nzval[t.di], t.ii, w);
            if t.dj != NONE {
                add_outer(&mut self.nzval[t.dj], t.jj, w);
            }
            if t.off != NONE {
                let b = &mut self.nzval[t.off];
                for (b, ij) in b.iter_mut().zip(t.ij) {
                    *b += w * ij;
                }
            }
        }
        let ok = self
            .ldl
            .factor(&self.colptr, &self.rowval, &self.nzval, MIN_PIVOT);
        self.factor_s += t.elapsed().as_secs_f64();
        ok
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
