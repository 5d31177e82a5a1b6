//! Sparse `L D L^T` of a positive semidefinite matrix, for the active-set
//! solver's `A_P A_P^T`, and a nested-dissection ordering of robots.
//!
//! The factorisation is the up-looking algorithm of Davis's LDL (as in
//! qdldl): an elimination tree, column counts, then row `k` of `L` from a
//! sparse triangular solve over its reach. Buffers are kept between
//! factorisations, so refactoring allocates nothing once they have grown.
//! A pivot below `eps` times its diagonal marks a row that depends on the
//! rows before it; it is *dropped*: its column of `L` is zero and its
//! unknown is 0 in every solve, exactly as if the row and column were not
//! in the matrix.
//!
//! The ordering: rows are eliminated by the robots they touch, robots in
//! nested-dissection order (split the robots at the median of the wider
//! axis; the robots within `band` of the cut on one side separate the
//! halves, since no row couples robots farther apart; order the halves
//! recursively, the separator last). On the 2-D contact graphs of a crowd
//! this keeps the fill near that of AMD at a fraction of its cost.

const NONE: usize = usize::MAX;

/// One step of a row's reach in the elimination tree (`parent`): the path
/// from `i` up to the first node already marked `k` is marked and put in
/// `pattern[..top]`, ahead of what is there, in topological order; returns
/// the new `top`. `pattern[..len]` is scratch for the path, so `top` must
/// leave room for it (`pattern` as long as the matrix).
#[inline]
pub(crate) fn push_reach(
    mut i: usize,
    k: usize,
    parent: &[usize],
    flag: &mut [usize],
    pattern: &mut [usize],
    mut top: usize,
) -> usize {
    let mut len = 0;
    while flag[i] != k {
        pattern[len] = i;
        len += 1;
        flag[i] = k;
        i = parent[i];
    }
    while len > 0 {
        top -= 1;
        len -= 1;
        pattern[top] = pattern[len];
    }
    top
}

/// A factorisation and its reusable buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct SparseLdl {
    n: usize,
    parent: Vec<usize>,
    lnz: Vec<usize>,
    lp: Vec<usize>,
    li: Vec<usize>,
    lx: Vec<f64>,
    dinv: Vec<f64>,
    dropped: Vec<bool>,
    flag: Vec<usize>,
    pattern: Vec<usize>,
    y: Vec<f64>,
    fill: Vec<usize>,
    seen: Vec<u32>,
    stamp: u32,
    reach: Vec<usize>,
}

impl SparseLdl {
    /// Factor the `n x n` matrix whose upper triangle is the CSC
    /// `colptr/rowval/nzval` (rows ascending, diagonal present in every
    /// column). Returns the number of dropped rows (see [`Self::is_dropped`]).
    pub(crate) fn factor(
        &mut self,
        n: usize,
        colptr: &[usize],
        rowval: &[usize],
        nzval: &[f64],
        eps: f64,
    ) -> usize {
        self.analyse(n, colptr, rowval);
        self.refactor(colptr, rowval, nzval, eps)
    }

    /// The symbolic part of [`Self::factor`]: the elimination tree and the
    /// column counts of `L` for the pattern `colptr/rowval` (upper
    /// triangle, as for [`Self::factor`]).
    pub(crate) fn analyse(&mut self, n: usize, colptr: &[usize], rowval: &[usize]) {
        self.n = n;
        self.symbolic(n, colptr, rowval);
    }

    /// The numeric part of [`Self::factor`] for new values on the pattern
    /// last given to [`Self::analyse`]. Returns the number of dropped rows.
    pub(crate) fn refactor(
        &mut self,
        colptr: &[usize],
        rowval: &[usize],
        nzval: &[f64],
        eps: f64,
    ) -> usize {
        let n = self.n;
        let nnz = self.lp[n];
        self.li.clear();
        self.li.resize(nnz, 0);
        self.lx.clear();
        self.lx.resize(nnz, 0.0);
        self.dinv.clear();
        self.dinv.resize(n, 0.0);
        self.dropped.clear();
        self.dropped.resize(n, false);
        self.y.clear();
        self.y.resize(n, 0.0);
        self.pattern.clear();
        self.pattern.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.lp[..n]);
        for f in &mut self.flag {
            *f = NONE;
        }
        let mut dropped = 0;
        for k in 0..n {
            // Scatter column k of the upper triangle; find the reach of row k.
            let mut top = n;
            self.flag[k] = k;
            let mut diag = 0.0;
            for p in colptr[k]..colptr[k + 1] {
                let i = rowval[p];
                if i == k {
                    diag = nzval[p];
                    continue;
                }
                self.y[i] += nzval[p];
                top = push_reach(i, k, &self.parent, &mut self.flag, &mut self.pattern, top);
            }
            let mut d = diag;
            for t in top..n {
                let i = self.pattern[t];
                let yi = self.y[i];
                self.y[i] = 0.0;
                for p in self.lp[i]..self.fill[i] {
                    self.y[self.li[p]] -= self.lx[p] * yi;
                }
                let l = yi * self.dinv[i];
                d -= l * yi;
                let p = self.fill[i];
                self.li[p] = k;
                self.lx[p] = l;
                self.fill[i] += 1;
            }
            if d > eps * diag && d.is_finite() {
                self.dinv[k] = 1.0 / d;
            } else {
                self.dinv[k] = 0.0;
                self.dropped[k] = true;
                dropped += 1;
            }
        }
        dropped
    }

    /// Elimination tree and column pointers of `L`.
    fn symbolic(&mut self, n: usize, colptr: &[usize], rowval: &[usize]) {
        self.parent.clear();
        self.parent.resize(n, NONE);
        self.lnz.clear();
        self.lnz.resize(n, 0);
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
                    self.lnz[i] += 1;
                    self.flag[i] = k;
                    i = self.parent[i];
                }
            }
        }
        self.lp.clear();
        self.lp.push(0);
        for k in 0..n {
            let next = self.lp[k] + self.lnz[k];
            self.lp.push(next);
        }
    }

    /// Whether row `k` was dropped as dependent.
    pub(crate) fn is_dropped(&self, k: usize) -> bool {
        self.dropped[k]
    }

    /// Solve in place (dropped unknowns come out 0).
    pub(crate) fn solve(&self, x: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            let xk = x[k];
            if xk != 0.0 {
                for p in self.lp[k]..self.fill[k] {
                    x[self.li[p]] -= self.lx[p] * xk;
                }
            }
        }
        self.finish_solve(x);
    }

    /// [`Self::solve`] for a right side whose nonzeros are all at the
    /// indices `nz`: the forward solve only visits their ancestors in the
    /// elimination tree (Gilbert and Peierls).
    pub(crate) fn solve_sparse(&mut self, x: &mut [f64], nz: &[usize]) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.seen.len() != self.n {
            self.seen.clear();
            self.seen.resize(self.n, 0);
        }
        self.reach.clear();
        for &i in nz {
            let mut i = i;
            while i != NONE && self.seen[i] != self.stamp {
                self.seen[i] = self.stamp;
                self.reach.push(i);
                i = self.parent[i];
            }
        }
        // Ancestors have higher indices: ascending order is topological.
        self.reach.sort_unstable();
        for &k in &self.reach {
            let xk = x[k];
            if xk != 0.0 {
                for p in self.lp[k]..self.fill[k] {
                    x[self.li[p]] -= self.lx[p] * xk;
                }
            }
        }
        self.finish_solve(x);
    }

    /// The diagonal and backward parts of a solve.
    fn finish_solve(&self, x: &mut [f64]) {
        let n = self.n;
        for (v, d) in x[..n].iter_mut().zip(&self.dinv) {
            *v *= d;
        }
        for k in (0..n).rev() {
            let mut s = x[k];
            for p in self.lp[k]..self.fill[k] {
                s -= self.lx[p] * x[self.li[p]];
            }
            x[k] = s;
        }
        for (v, &dropped) in x[..n].iter_mut().zip(&self.dropped) {
            if dropped {
                *v = 0.0;
            }
        }
    }
}

/// Minimum-degree ranks of the `n` nodes of the graph with `edges`
/// (`rank[i]`, 0 first): repeatedly eliminate a node of least degree in
/// the elimination graph (ties to the lowest index), its neighbours
/// becoming a clique. The elimination graph is kept as bit sets, so this
/// is for graphs of up to a few thousand nodes (`O(n^2 / 64)` words).
pub(crate) fn minimum_degree(
    n: usize,
    edges: impl Iterator<Item = (usize, usize)>,
    work: &mut Vec<u64>,
    rank: &mut Vec<usize>,
) {
    let words = n.div_ceil(64);
    work.clear();
    work.resize(n * words, 0);
    for (a, b) in edges {
        if a != b {
            work[a * words + b / 64] |= 1 << (b % 64);
            work[b * words + a / 64] |= 1 << (a % 64);
        }
    }
    let mut degree: Vec<u32> = (0..n)
        .map(|v| {
            work[v * words..(v + 1) * words]
                .iter()
                .map(|w| w.count_ones())
                .sum()
        })
        .collect();
    rank.clear();
    rank.resize(n, NONE);
    let mut row = vec![0u64; words];
    for next in 0..n {
        let v = (0..n)
            .filter(|&v| rank[v] == NONE)
            .min_by_key(|&v| degree[v])
            .expect("a node is left");
        rank[v] = next;
        row.copy_from_slice(&work[v * words..(v + 1) * words]);
        // v leaves the graph; its neighbours become a clique.
        for (wi, &bits) in row.iter().enumerate() {
            let mut bits = bits;
            while bits != 0 {
                let a = wi * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let adj = &mut work[a * words..(a + 1) * words];
                let mut d = 0;
                for (x, &r) in adj.iter_mut().zip(&row) {
                    *x |= r;
                }
                adj[a / 64] &= !(1 << (a % 64));
                adj[v / 64] &= !(1 << (v % 64));
                for x in adj.iter() {
                    d += x.count_ones();
                }
                degree[a] = d;
            }
        }
    }
}

/// Nested-dissection ranks of `points` (see the module docs): `rank[i]`,
/// 0 first. `band_m` is the longest distance a row spans.
pub(crate) fn nested_dissection(points: &[[f64; 2]], band_m: f64, rank: &mut Vec<usize>) {
    let mut ids: Vec<usize> = (0..points.len()).collect();
    rank.clear();
    rank.resize(points.len(), 0);
    let mut next = 0;
    dissect(points, band_m, &mut ids, rank, &mut next);
}

fn dissect(
    points: &[[f64; 2]],
    band: f64,
    ids: &mut [usize],
    rank: &mut [usize],
    next: &mut usize,
) {
    const LEAF: usize = 12;
    let number = |ids: &[usize], rank: &mut [usize], next: &mut usize| {
        for &i in ids {
            rank[i] = *next;
            *next += 1;
        }
    };
    if ids.len() <= LEAF {
        number(ids, rank, next);
        return;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &i in ids.iter() {
        for a in 0..2 {
            lo[a] = lo[a].min(points[i][a]);
            hi[a] = hi[a].max(points[i][a]);
        }
    }
    let axis = usize::from(hi[1] - lo[1] > hi[0] - lo[0]);
    ids.sort_unstable_by(|&a, &b| points[a][axis].total_cmp(&points[b][axis]));
    let mid = ids.len() / 2;
    let cut = points[ids[mid]][axis];
    // ids[..mid] lie below the cut; the separator is the part within band of it.
    let sep_start = ids[..mid].partition_point(|&i| points[i][axis] < cut - band);
    if mid - sep_start > ids.len() / 2 || sep_start == 0 {
        number(ids, rank, next);
        return;
    }
    let (left, rest) = ids.split_at_mut(sep_start);
    let (sep, right) = rest.split_at_mut(mid - sep_start);
    dissect(points, band, left, rank, next);
    dissect(points, band, right, rank, next);
    number(sep, rank, next);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Upper triangle of a dense symmetric matrix in CSC.
    fn csc(a: &[Vec<f64>]) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = a.len();
        let (mut cp, mut rv, mut nz) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for (i, row) in a.iter().enumerate().take(j + 1) {
                if row[j] != 0.0 || i == j {
                    rv.push(i);
                    nz.push(row[j]);
                }
            }
            cp.push(rv.len());
        }
        (cp, rv, nz)
    }

    #[test]
    fn solves_a_small_spd_system() {
        let a = vec![
            vec![4.0, 1.0, 0.0, 1.0],
            vec![1.0, 3.0, 1.0, 0.0],
            vec![0.0, 1.0, 2.0, 0.5],
            vec![1.0, 0.0, 0.5, 3.0],
        ];
        let (cp, rv, nz) = csc(&a);
        let mut f = SparseLdl::default();
        assert_eq!(f.factor(4, &cp, &rv, &nz, 1e-12), 0);
        let x_true = [1.0, -2.0, 0.5, 3.0];
        let mut b: Vec<f64> = a
            .iter()
            .map(|r| r.iter().zip(&x_true).map(|(a, x)| a * x).sum())
            .collect();
        f.solve(&mut b);
        for (x, t) in b.iter().zip(&x_true) {
            assert!((x - t).abs() < 1e-12, "{b:?}");
        }
    }

    #[test]
    fn a_dependent_row_is_dropped_as_if_absent() {
        // Rows of A: e1, e2, e1 + e2 (dependent): G = A A^T.
        let a = vec![
            vec![1.0, 0.0, 1.0],
            vec![0.0, 1.0, 1.0],
            vec![1.0, 1.0, 2.0],
        ];
        let (cp, rv, nz) = csc(&a);
        let mut f = SparseLdl::default();
        assert_eq!(f.factor(3, &cp, &rv, &nz, 1e-10), 1);
        assert!(f.is_dropped(2));
        let mut b = [3.0, -1.0, 7.0];
        f.solve(&mut b);
        assert_eq!(b, [3.0, -1.0, 0.0]);
    }

    #[test]
    fn dissection_ranks_are_a_permutation_with_separators_last() {
        let points: Vec<[f64; 2]> = (0..100)
            .map(|i| [0.3 * (i % 10) as f64, 0.3 * (i / 10) as f64])
            .collect();
        let mut rank = Vec::new();
        nested_dissection(&points, 0.45, &mut rank);
        let mut seen = rank.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..100).collect::<Vec<_>>());
        // The last robots numbered lie near the first cut (x = 1.5 m).
        let last = rank.iter().position(|&r| r == 99).unwrap();
        assert!((points[last][0] - 1.5).abs() <= 0.45 + 1e-9);
    }
}
