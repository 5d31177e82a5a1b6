//! Uniform grid for neighbour queries: no all-pairs loop.
//!
//! Points are counting-sorted into square cells of side `cell_m >= radius`,
//! so every neighbour within `radius` lies in the 3 x 3 cells around a point.
//! Buffers are reused between builds.

/// A grid over a set of points (some may be left out).
#[derive(Clone, Debug, Default)]
pub(crate) struct Grid {
    cell_m: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    cell_start: Vec<usize>,
    items: Vec<usize>,
    cell_of: Vec<usize>,
}

const OUT: usize = usize::MAX;

impl Grid {
    /// Sort the points with `include(i)` into cells of at least `cell_m`
    /// (grown if the points are spread so thinly that cells would outnumber
    /// them by far). The points must be finite.
    pub(crate) fn build(
        &mut self,
        points: &[[f64; 2]],
        include: impl Fn(usize) -> bool,
        cell_m: f64,
    ) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut n = 0usize;
        for (i, p) in points.iter().enumerate() {
            if include(i) {
                n += 1;
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        self.cell_of.clear();
        self.cell_of.resize(points.len(), OUT);
        self.items.clear();
        self.cell_start.clear();
        if n == 0 {
            self.nx = 0;
            self.ny = 0;
            self.cell_start.push(0);
            return;
        }
        let max_cells = (4 * n + 16) as f64;
        let extent = [hi[0] - lo[0], hi[1] - lo[1]];
        let mut cell = cell_m;
        if extent.iter().all(|e| e.is_finite()) {
            loop {
                let fx = (extent[0] / cell).floor() + 1.0;
                let fy = (extent[1] / cell).floor() + 1.0;
                if fx * fy <= max_cells {
                    self.nx = fx as usize;
                    self.ny = fy as usize;
                    break;
                }
                cell *= 2.0;
            }
        } else {
            // Coordinates near f64::MAX: one cell holds everything.
            cell = f64::INFINITY;
            self.nx = 1;
            self.ny = 1;
        }
        self.cell_m = cell;
        self.origin = lo;
        let ncell = self.nx * self.ny;
        self.cell_start.resize(ncell + 1, 0);
        for (i, p) in points.iter().enumerate() {
            if include(i) {
                let c = self.cell_index(*p);
                self.cell_of[i] = c;
                self.cell_start[c + 1] += 1;
            }
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.items.resize(n, 0);
        let mut fill = self.cell_start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c != OUT {
                self.items[fill[c]] = i;
                fill[c] += 1;
            }
        }
    }

    fn coords(&self, p: [f64; 2]) -> (usize, usize) {
        let cx = ((p[0] - self.origin[0]) / self.cell_m) as usize;
        let cy = ((p[1] - self.origin[1]) / self.cell_m) as usize;
        (cx.min(self.nx - 1), cy.min(self.ny - 1))
    }

    fn cell_index(&self, p: [f64; 2]) -> usize {
        let (cx, cy) = self.coords(p);
        cy * self.nx + cx
    }

    /// Call `f(j)` for every included `j != i` with `|p_j - p_i| <= radius`
    /// (`radius <= cell_m`); unsorted. `i` itself must be included.
    pub(crate) fn for_each_neighbour(
        &self,
        i: usize,
        points: &[[f64; 2]],
        radius: f64,
        mut f: impl FnMut(usize),
    ) {
        debug_assert!(radius <= self.cell_m);
        let c = self.cell_of[i];
        if c == OUT {
            return;
        }
        let (cx, cy) = (c % self.nx, c / self.nx);
        let r2 = radius * radius;
        let p = points[i];
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            for x in cx.saturating_sub(1)..=(cx + 1).min(self.nx - 1) {
                let cell = y * self.nx + x;
                for &j in &self.items[self.cell_start[cell]..self.cell_start[cell + 1]] {
                    if j != i {
                        let (dx, dy) = (points[j][0] - p[0], points[j][1] - p[1]);
                        if dx * dx + dy * dy <= r2 {
                            f(j);
                        }
                    }
                }
            }
        }
    }

    /// Every included pair `(i, j)`, `i < j`, within `radius`, sorted.
    pub(crate) fn pairs_within(
        &self,
        points: &[[f64; 2]],
        radius: f64,
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        for i in 0..self.cell_of.len() {
            self.for_each_neighbour(i, points, radius, |j| {
                if j > i {
                    out.push((i, j));
                }
            });
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn pairs_match_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut grid = Grid::default();
        let mut pairs = Vec::new();
        for n in [0usize, 1, 2, 17, 300] {
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.random_range(-2.0..2.0), rng.random_range(-1.0..1.0)])
                .collect();
            let include = |i: usize| i % 7 != 3;
            grid.build(&pts, include, 0.3);
            grid.pairs_within(&pts, 0.3, &mut pairs);
            let mut brute = Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let d2 = (pts[i][0] - pts[j][0]).powi(2) + (pts[i][1] - pts[j][1]).powi(2);
                    if include(i) && include(j) && d2 <= 0.09 {
                        brute.push((i, j));
                    }
                }
            }
            assert_eq!(pairs, brute, "n = {n}");
        }
    }

    #[test]
    fn far_flung_points_do_not_blow_up_the_grid() {
        let pts = [[0.0, 0.0], [1e300, -1e300], [0.1, 0.0]];
        let mut grid = Grid::default();
        grid.build(&pts, |_| true, 0.2);
        assert!(grid.nx * grid.ny <= 4 * 3 + 16);
        let mut pairs = Vec::new();
        grid.pairs_within(&pts, 0.2, &mut pairs);
        assert_eq!(pairs, vec![(0, 2)]);
    }
}
