//! Coverage control: Lloyd's algorithm on a density over a rectangle
//! (Cortes, Martinez, Karatas and Bullo, "Coverage control for mobile
//! sensing networks", IEEE T-RA 2004).
//!
//! Robots at `p_i` cover a region `Q` with density `phi`; the coverage cost
//! is
//!
//! ```text
//! H(p) = integral_Q min_i |q - p_i|^2 phi(q) dq
//! ```
//!
//! Its gradient with respect to `p_i` is `2 M_i (p_i - c_i)`, with `M_i` the
//! mass and `c_i` the centroid of robot `i`'s Voronoi cell `V_i` under
//! `phi`; the law `u_i = k (c_i - p_i)` decreases `H` and the robots settle
//! in a centroidal Voronoi configuration. Here `Q` is a grid of cells and
//! every integral is a sum over the cells.

/// A density on a grid over the rectangle `[x_min, x_max, y_min, y_max]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Density {
    region_m: [f64; 4],
    nx: usize,
    ny: usize,
    /// Weight of each cell, row-major from the bottom row (`y_min`) up.
    weights: Vec<f64>,
}

/// Why a density cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DensityError {
    /// No rows, or rows of different widths.
    #[error("the image must have at least one row, all of the same width ({0})")]
    BadImage(String),
    /// The region is empty or a weight is negative or not finite.
    #[error("the region must have x_min < x_max, y_min < y_max, the weights >= 0 and not all 0")]
    BadValues,
}

impl Density {
    /// A density drawn as text: `rows[0]` is the top row of the region, a
    /// space or `.` is a pixel of weight `background`, any other character
    /// one of weight `ink`. Each pixel is split into `subdivisions^2` cells
    /// so that centroids are finer than the drawing.
    ///
    /// # Errors
    /// [`DensityError`] for an empty or ragged image, an empty region or
    /// bad weights.
    pub fn from_text_image(
        rows: &[impl AsRef<str>],
        region_m: [f64; 4],
        ink: f64,
        background: f64,
        subdivisions: usize,
    ) -> Result<Self, DensityError> {
        let width = rows.first().map_or(0, |r| r.as_ref().chars().count());
        if width == 0 || rows.iter().any(|r| r.as_ref().chars().count() != width) {
            return Err(DensityError::BadImage(format!(
                "{} rows, widths {:?}",
                rows.len(),
                rows.iter()
                    .map(|r| r.as_ref().chars().count())
                    .collect::<Vec<_>>()
            )));
        }
        let ok = |w: f64| w.is_finite() && w >= 0.0;
        let [x0, x1, y0, y1] = region_m;
        if !(x0 < x1 && y0 < y1 && ok(ink) && ok(background) && ink + background > 0.0) {
            return Err(DensityError::BadValues);
        }
        let s = subdivisions.max(1);
        let (nx, ny) = (width * s, rows.len() * s);
        let mut weights = vec![0.0; nx * ny];
        for (r, row) in rows.iter().enumerate() {
            for (c, ch) in row.as_ref().chars().enumerate() {
                let w = if ch == ' ' || ch == '.' {
                    background
                } else {
                    ink
                };
                // Text row r counts from the top; grid rows from the bottom.
                let gy0 = (rows.len() - 1 - r) * s;
                for gy in gy0..gy0 + s {
                    for gx in c * s..(c + 1) * s {
                        weights[gy * nx + gx] = w;
                    }
                }
            }
        }
        Ok(Self {
            region_m,
            nx,
            ny,
            weights,
        })
    }

    /// The rectangle `[x_min, x_max, y_min, y_max]` (m).
    #[must_use]
    pub fn region_m(&self) -> [f64; 4] {
        self.region_m
    }

    /// Area of one cell (m^2).
    #[must_use]
    pub fn cell_area_m2(&self) -> f64 {
        let [x0, x1, y0, y1] = self.region_m;
        (x1 - x0) * (y1 - y0) / (self.nx * self.ny) as f64
    }

    /// Centre of cell `(gx, gy)` and its weight, for every cell.
    pub fn cells(&self) -> impl Iterator<Item = ([f64; 2], f64)> + '_ {
        let [x0, x1, y0, y1] = self.region_m;
        let (dx, dy) = ((x1 - x0) / self.nx as f64, (y1 - y0) / self.ny as f64);
        (0..self.ny).flat_map(move |gy| {
            (0..self.nx).map(move |gx| {
                (
                    [x0 + (gx as f64 + 0.5) * dx, y0 + (gy as f64 + 0.5) * dy],
                    self.weights[gy * self.nx + gx],
                )
            })
        })
    }

    /// The Voronoi cells of `positions` under the density: per robot its
    /// mass `M_i` (weight x m^2) and centroid `c_i` (`None` for a cell of
    /// zero mass), and the coverage cost `H` (weight x m^4). Ties go to the
    /// lower index.
    #[must_use]
    pub fn voronoi(&self, positions: &[[f64; 2]]) -> Voronoi {
        let n = positions.len();
        let mut mass = vec![0.0; n];
        let mut moment = vec![[0.0, 0.0]; n];
        let mut cost = 0.0;
        let area = self.cell_area_m2();
        if n == 0 {
            return Voronoi {
                mass_m2: mass,
                centroids_m: Vec::new(),
                cost,
            };
        }
        for (q, w) in self.cells() {
            if w == 0.0 {
                continue;
            }
            let (mut best, mut best_d2) = (0, f64::INFINITY);
            for (i, p) in positions.iter().enumerate() {
                let d2 = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                if d2 < best_d2 {
                    (best, best_d2) = (i, d2);
                }
            }
            let m = w * area;
            mass[best] += m;
            moment[best][0] += m * q[0];
            moment[best][1] += m * q[1];
            cost += m * best_d2;
        }
        let centroids_m = mass
            .iter()
            .zip(&moment)
            .map(|(m, s)| (*m > 0.0).then(|| [s[0] / m, s[1] / m]))
            .collect();
        Voronoi {
            mass_m2: mass,
            centroids_m,
            cost,
        }
    }
}

/// The density-weighted Voronoi partition of a set of robots.
#[derive(Debug, Clone, PartialEq)]
pub struct Voronoi {
    /// `M_i` per robot.
    pub mass_m2: Vec<f64>,
    /// `c_i` per robot (`None` for an empty cell).
    pub centroids_m: Vec<Option<[f64; 2]>>,
    /// The coverage cost `H`.
    pub cost: f64,
}

/// Lloyd's law for one robot: `u = k (c - p)`; zero for an empty cell.
#[must_use]
pub fn lloyd_velocity(position: [f64; 2], centroid: Option<[f64; 2]>, gain: f64) -> [f64; 2] {
    centroid.map_or([0.0, 0.0], |c| {
        [gain * (c[0] - position[0]), gain * (c[1] - position[1])]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_square_by_hand() {
        // One robot on a uniform unit square: centroid (0.5, 0.5), mass 1,
        // cost from the centre = integral |q - c|^2 = 1/6 (up to the grid).
        let d = Density::from_text_image(&["#"], [0.0, 1.0, 0.0, 1.0], 1.0, 0.0, 100).unwrap();
        let v = d.voronoi(&[[0.5, 0.5]]);
        let c = v.centroids_m[0].unwrap();
        assert!((c[0] - 0.5).abs() < 1e-12 && (c[1] - 0.5).abs() < 1e-12);
        assert!((v.mass_m2[0] - 1.0).abs() < 1e-9);
        assert!((v.cost - 1.0 / 6.0).abs() < 1e-4, "{}", v.cost);
        // Two robots split it in halves: centroids at x = 0.25 and 0.75.
        let v = d.voronoi(&[[0.2, 0.5], [0.8, 0.5]]);
        assert!((v.centroids_m[0].unwrap()[0] - 0.25).abs() < 1e-9);
        assert!((v.centroids_m[1].unwrap()[0] - 0.75).abs() < 1e-9);
    }

    #[test]
    fn image_rows_count_from_the_top() {
        // Ink only in the top-left pixel of a 2 x 2 image on [0, 2]^2.
        let d = Density::from_text_image(&["# ", "  "], [0.0, 2.0, 0.0, 2.0], 1.0, 0.0, 1).unwrap();
        let v = d.voronoi(&[[1.0, 1.0]]);
        assert_eq!(v.centroids_m[0], Some([0.5, 1.5]));
        assert!(Density::from_text_image(&["# ", "#"], [0.0, 1.0, 0.0, 1.0], 1.0, 0.0, 1).is_err());
        assert!(Density::from_text_image(&["#"], [1.0, 0.0, 0.0, 1.0], 1.0, 0.0, 1).is_err());
    }

    #[test]
    fn lloyd_decreases_the_cost() {
        let d = Density::from_text_image(
            &["##  ", "#   ", "####"],
            [-1.0, 1.0, -0.6, 0.6],
            1.0,
            0.05,
            4,
        )
        .unwrap();
        let mut p = vec![[-0.9, -0.5], [-0.8, -0.5], [-0.7, -0.5], [-0.6, -0.5]];
        let mut last = f64::INFINITY;
        for _ in 0..400 {
            let v = d.voronoi(&p);
            assert!(v.cost <= last + 1e-12, "{} > {last}", v.cost);
            last = v.cost;
            for (q, c) in p.iter_mut().zip(&v.centroids_m) {
                let u = lloyd_velocity(*q, *c, 1.0);
                q[0] += 0.05 * u[0];
                q[1] += 0.05 * u[1];
            }
        }
        let v = d.voronoi(&p);
        for (q, c) in p.iter().zip(&v.centroids_m) {
            let c = c.unwrap();
            assert!((q[0] - c[0]).hypot(q[1] - c[1]) < 1e-3);
        }
        assert_eq!(lloyd_velocity([0.0, 0.0], None, 1.0), [0.0, 0.0]);
    }
}
