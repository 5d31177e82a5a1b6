//! The blurred marker: what a marker of known code looks like in the frame, for reading
//! (`decode`) and for fitting its outline (`align`).
//!
//! A marker of `n x n` data bits is `cells = n + 2` cells a side (the black border
//! included), with a one-cell white quiet zone around it and, beyond that, whatever the
//! marker sits on. In the marker's cell coordinates `q = (x, y)` (the marker square is
//! `0..cells`, the outline's corner 0 at the origin) the image is, in linear light,
//!
//! ```text
//! I(q) = a + c W(q) + e O(q)
//! ```
//!
//! with `W` the white (the quiet zone ring and the white data cells) and `O` the outside,
//! both blurred by an isotropic Gaussian of `s` cells (the lens and the pixel's own area);
//! `a` is the black level, `a + c` the white, `a + e` the outside. Both are separable per
//! cell: `W = Qx Qy - Mx My + sum_white Dx_c Dy_r` and `O = 1 - Qx Qy`, with `Q` the blurred
//! mass of `-1..cells + 1` on one axis, `M` of the marker `0..cells` and `D_c` of data
//! column `c`. Across a 12 px marker the camera's map from cells to pixels is affine to a
//! hundredth of a pixel (perspective and lens distortion bend it by less), so the
//! outline is an affine map `q = L (p - origin) + u`.

use crate::refine::{GrayView, linear_lut};

/// `$body` with `$side` (a code's bits a side) bound to a constant where it is one of
/// the dictionaries' (4 to 7): a per-pixel loop's inlined helpers then run over cells and
/// boundaries of a known count, unrolled, and an axis is zeroed by a few stores.
macro_rules! with_side {
    ($n:expr, $side:ident => $body:expr) => {
        match $n {
            4 => {
                let $side = 4;
                $body
            }
            5 => {
                let $side = 5;
                $body
            }
            6 => {
                let $side = 6;
                $body
            }
            7 => {
                let $side = 7;
                $body
            }
            $side => $body,
        }
    };
}
pub(crate) use with_side;

/// Most cells a side (7 x 7 data bits and the border).
pub const MAX_CELLS: usize = 9;
/// Boundaries on one axis: `-1..=cells + 1`.
pub const MAX_BOUNDS: usize = MAX_CELLS + 3;

/// Where the pixels are modelled: the same blurred pattern is affine in linear light if
/// the blur happened in light (a lens), in code values if it happened to the encoded
/// image (a filter, or a renderer that blends in sRGB).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    Linear,
    Code,
}

impl Domain {
    /// A level of the domain -> sRGB code value (0..255).
    #[must_use]
    pub fn to_code(self, v: f64) -> f64 {
        match self {
            Domain::Linear => 255.0 * srgb(v),
            Domain::Code => 255.0 * v.clamp(0.0, 1.0),
        }
    }
}

/// The pixels around a marker: values, weights, positions.
pub struct Samples {
    pub domain: Domain,
    /// Linear light (0..1) or code values / 255.
    pub values: Vec<f64>,
    /// Weighted, residuals are in grey levels, where an 8-bit sensor's noise is even:
    /// `1 / (d linear / d code value)^2` in linear light, `255^2` in code values.
    pub weights: Vec<f64>,
    codes: Vec<u8>,
    /// Pixel centres relative to the outline's origin (`Affine::origin`).
    pub at_px: Vec<[f64; 2]>,
}

impl Samples {
    /// Each pixel's value, weight and centre, in order.
    pub fn iter(&self) -> impl Iterator<Item = (f64, f64, [f64; 2])> + '_ {
        self.values
            .iter()
            .zip(&self.weights)
            .zip(&self.at_px)
            .map(|((y, w), at)| (*y, *w, *at))
    }

    /// The pixels whose centres `to_cells` maps into `-margin..cells + margin` on both
    /// axes; `None` near the image's edge or for too few.
    pub fn gather(
        img: &GrayView<'_>,
        to_cells: &Affine,
        cells: f64,
        margin: f64,
    ) -> Option<Samples> {
        let corners = to_cells.corners(cells, margin)?;
        let lo = |k: usize| corners.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = |k: usize| {
            corners
                .iter()
                .map(|p| p[k])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let (x0, x1) = (lo(0).floor(), hi(0).ceil());
        let (y0, y1) = (lo(1).floor(), hi(1).ceil());
        if !(x0 >= 0.0 && y0 >= 0.0 && x1 < img.width as f64 && y1 < img.height as f64) {
            return None;
        }
        let lut = linear_lut();
        let weights = code_weights();
        let origin = to_cells.origin;
        let (lo_c, hi_c) = (-margin, cells + margin);
        let mut out = Samples {
            domain: Domain::Linear,
            values: Vec::with_capacity(256),
            weights: Vec::with_capacity(256),
            codes: Vec::with_capacity(256),
            at_px: Vec::with_capacity(256),
        };
        for y in y0 as usize..=y1 as usize {
            for x in x0 as usize..=x1 as usize {
                // Through `i32` (exact here): `usize -> f64` is several instructions.
                let p = [
                    f64::from(x as i32) - origin[0],
                    f64::from(y as i32) - origin[1],
                ];
                let q = to_cells.apply(p);
                if (lo_c..=hi_c).contains(&q[0]) && (lo_c..=hi_c).contains(&q[1]) {
                    let code = usize::from(img.data[y * img.step + x]);
                    out.values.push(f64::from(lut[code]));
                    out.weights.push(weights[code]);
                    out.codes.push(code as u8);
                    out.at_px.push(p);
                }
            }
        }
        (out.values.len() >= 16).then_some(out)
    }

    /// The same pixels in `domain`.
    #[must_use]
    pub fn in_domain(&self, domain: Domain) -> Samples {
        let lut = linear_lut();
        let weights = code_weights();
        let (values, w) = match domain {
            Domain::Linear => (
                self.codes
                    .iter()
                    .map(|&c| f64::from(lut[usize::from(c)]))
                    .collect(),
                self.codes
                    .iter()
                    .map(|&c| weights[usize::from(c)])
                    .collect(),
            ),
            Domain::Code => (
                self.codes.iter().map(|&c| f64::from(c) / 255.0).collect(),
                vec![255.0 * 255.0; self.codes.len()],
            ),
        };
        Samples {
            domain,
            values,
            weights: w,
            codes: self.codes.clone(),
            at_px: self.at_px.clone(),
        }
    }
}

/// Image -> marker cells: `q = L (p - origin) + u`, `p` in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    pub l: [[f64; 2]; 2],
    pub u: [f64; 2],
    pub origin: [f64; 2],
}

impl Affine {
    /// The affine map that takes the outline's corners (pixels) nearest, in least
    /// squares, to the cell square's `(0, 0), (cells, 0), (cells, cells), (0, cells)`.
    pub fn from_corners(corners_px: &[[f64; 2]; 4], cells: f64) -> Option<Affine> {
        let origin = [
            0.25 * corners_px.iter().map(|p| p[0]).sum::<f64>(),
            0.25 * corners_px.iter().map(|p| p[1]).sum::<f64>(),
        ];
        let q = [[0.0, 0.0], [cells, 0.0], [cells, cells], [0.0, cells]];
        // With p centred and the square's corners centred, L = (sum q' p'^T)(sum p' p'^T)^-1.
        let (mut spp, mut sqp) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
        for (p, q) in corners_px.iter().zip(q) {
            let pc = [p[0] - origin[0], p[1] - origin[1]];
            let qc = [q[0] - 0.5 * cells, q[1] - 0.5 * cells];
            for i in 0..2 {
                for j in 0..2 {
                    spp[i][j] += pc[i] * pc[j];
                    sqp[i][j] += qc[i] * pc[j];
                }
            }
        }
        let inv = inv2(spp)?;
        let l = mul2(sqp, inv);
        let out = Affine {
            l,
            u: [0.5 * cells, 0.5 * cells],
            origin,
        };
        out.l.iter().flatten().all(|v| v.is_finite()).then_some(out)
    }

    /// Cell coordinates of the pixel at `p` (relative to `origin`).
    #[must_use]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.l[0][0] * p[0] + self.l[0][1] * p[1] + self.u[0],
            self.l[1][0] * p[0] + self.l[1][1] * p[1] + self.u[1],
        ]
    }

    /// The corners (pixels, absolute) of the square `-margin..cells + margin`.
    #[must_use]
    pub fn corners(&self, cells: f64, margin: f64) -> Option<[[f64; 2]; 4]> {
        let inv = inv2(self.l)?;
        let (a, b) = (-margin, cells + margin);
        let q = [[a, a], [b, a], [b, b], [a, b]];
        Some(q.map(|q| {
            let d = [q[0] - self.u[0], q[1] - self.u[1]];
            [
                self.origin[0] + inv[0][0] * d[0] + inv[0][1] * d[1],
                self.origin[1] + inv[1][0] * d[0] + inv[1][1] * d[1],
            ]
        }))
    }

    /// Cells per pixel (the square root of the map's area scale).
    #[must_use]
    pub fn scale(&self) -> f64 {
        (self.l[0][0] * self.l[1][1] - self.l[0][1] * self.l[1][0])
            .abs()
            .sqrt()
    }
}

/// The blurred cell grid along one axis at coordinate `x`: the normal CDF and density at
/// the boundaries `-1, 0, .., cells + 1`, for a blur of `s` cells.
#[derive(Debug, Clone, Copy)]
pub struct Axis {
    pub cdf: [f64; MAX_BOUNDS],
    /// d cdf / dx at each boundary (`-density / s`).
    pub d_dx: [f64; MAX_BOUNDS],
    /// d cdf / ds at each boundary.
    pub d_ds: [f64; MAX_BOUNDS],
}

impl Axis {
    /// Boundaries further than this many blurs from `x` are taken as exactly 0 or 1 (the
    /// normal CDF is within 3.2e-5 of them there), with no derivatives. From 5 blurs
    /// (3e-7) the independent frames' errors did not change (found counts, worst position,
    /// heading RMS to the thousandth of a degree but for one case's 0.315 -> 0.307) and
    /// the readings took about 7 % less CPU.
    const REACH_BLURS: f64 = 4.0;

    #[cfg(test)]
    pub fn at(x: f64, s: f64, cells: usize) -> Axis {
        let mut out = Axis::new();
        out.set(x, s, cells);
        out
    }

    /// An axis to [`Axis::set`].
    pub fn new() -> Axis {
        Axis {
            cdf: [0.0; MAX_BOUNDS],
            d_dx: [0.0; MAX_BOUNDS],
            d_ds: [0.0; MAX_BOUNDS],
        }
    }

    /// The axis at coordinate `x` for a blur of `s` cells, in place: every boundary
    /// written once (a new axis a pixel, zeroed and returned, cost a fill and a copy of
    /// its 288 bytes, about 6 % of a first frame's instructions).
    #[inline(always)]
    pub fn set(&mut self, x: f64, s: f64, cells: usize) {
        let bounds = cells + 3;
        let inv = 1.0 / s;
        // Boundary k is at k - 1: those in (x - reach, x + reach) are computed, those below
        // are 0 and those above 1.
        let reach = Axis::REACH_BLURS * s;
        let (first, end) = reach_range(x, reach, bounds);
        let table = normal_table();
        // Below the reach 0, above it 1, no derivatives: the boundaries zeroed at once (a
        // few stores where `cells` is a constant of the caller's, no test a boundary), the
        // reach's computed, the ones above set.
        self.cdf[..bounds].fill(0.0);
        self.d_dx[..bounds].fill(0.0);
        self.d_ds[..bounds].fill(0.0);
        for k in first..end {
            let z = (boundary_at(k) - x) * inv;
            let (cdf, pdf) = normal_in(table, z);
            self.cdf[k] = cdf;
            self.d_dx[k] = -pdf * inv;
            self.d_ds[k] = -pdf * z * inv;
        }
        for c in &mut self.cdf[end..bounds] {
            *c = 1.0;
        }
    }

    /// The CDF alone at the boundaries (what [`Axis::set`] writes as `cdf`) into `cdf`, for
    /// sums that need no derivatives; the indices `first..end` computed (0 below, 1
    /// above).
    #[inline(always)]
    pub fn cdf_into(cdf: &mut [f64; MAX_BOUNDS], x: f64, s: f64, cells: usize) -> (usize, usize) {
        let bounds = cells + 3;
        let inv = 1.0 / s;
        let reach = Axis::REACH_BLURS * s;
        let (first, end) = reach_range(x, reach, bounds);
        let table = normal_table();
        *cdf = [0.0; MAX_BOUNDS];
        for (k, c) in cdf.iter_mut().enumerate().take(end).skip(first) {
            *c = normal_in(table, (boundary_at(k) - x) * inv).0;
        }
        for c in &mut cdf[end..bounds] {
            *c = 1.0;
        }
        (first, end)
    }

    /// Blurred mass between boundaries `from` and `to` (cell coordinates, `-1..=cells+1`)
    /// and its derivatives in x and s.
    #[must_use]
    pub fn mass(&self, from: i32, to: i32) -> [f64; 3] {
        let (i, j) = ((from + 1) as usize, (to + 1) as usize);
        [
            self.cdf[j] - self.cdf[i],
            self.d_dx[j] - self.d_dx[i],
            self.d_ds[j] - self.d_ds[i],
        ]
    }
}

/// The cell coordinate of boundary `k` (index `k`, at `k - 1`), as `k as f64 - 1.0`: through
/// `i32`, a single instruction, where `usize -> f64` is several without AVX-512.
#[inline(always)]
fn boundary_at(k: usize) -> f64 {
    f64::from(k as i32) - 1.0
}

/// The boundaries `first..end` (indices, boundary `k` at `k - 1`) within `reach` of `x`:
/// `first = ceil(x - reach + 1)`, `end = floor(x + reach + 1) + 1`, clamped to `0..=bounds`
/// (`end` no lower than `first`). In integers: without SSE4.1 `f64::floor` and `ceil` are
/// calls into libm, and this runs for every pixel of every evaluation of a fit.
#[inline(always)]
fn reach_range(x: f64, reach: f64, bounds: usize) -> (usize, usize) {
    if x.is_nan() || reach.is_nan() {
        return (0, 0);
    }
    let (lo, hi) = (x - reach + 1.0, x + reach + 1.0);
    let clamp = |v: f64| v.clamp(-1.0, bounds as f64 + 1.0);
    // `as i64` truncates towards zero: one up for a positive fraction (ceil), one down for
    // a negative one (floor).
    let (lo, hi) = (clamp(lo), clamp(hi));
    let t = lo as i64;
    let ceil = if (t as f64) < lo { t + 1 } else { t };
    let t = hi as i64;
    let floor = if (t as f64) > hi { t - 1 } else { t };
    let first = ceil.clamp(0, bounds as i64);
    let end = (floor + 1).clamp(first, bounds as i64);
    (first as usize, end as usize)
}

/// The standard normal CDF and density at `z`: a table of `1/64` steps over `-7..7`,
/// linearly interpolated (error under 1e-5 in the CDF, 2e-5 in the density), exact
/// outside.
#[must_use]
#[cfg(test)]
fn normal(z: f64) -> (f64, f64) {
    normal_in(normal_table(), z)
}

const NORMAL_STEPS: f64 = 64.0;
const NORMAL_HALF: usize = 7 * 64;

/// Per step `i`: the CDF and density at its start and their rises to the next step's,
/// `[c_i, d_i, c_{i+1} - c_i, d_{i+1} - d_i]` (one load a lookup).
fn normal_table() -> &'static [[f64; 4]] {
    static TABLE: std::sync::OnceLock<Vec<[f64; 4]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let at: Vec<(f64, f64)> = (0..=2 * NORMAL_HALF + 1)
            .map(|i| normal_exact((i as f64 - NORMAL_HALF as f64) / NORMAL_STEPS))
            .collect();
        at.windows(2)
            .map(|w| [w[0].0, w[0].1, w[1].0 - w[0].0, w[1].1 - w[0].1])
            .collect()
    })
}

#[inline]
fn normal_in(table: &[[f64; 4]], z: f64) -> (f64, f64) {
    let t = z * NORMAL_STEPS + NORMAL_HALF as f64;
    if !(t >= 0.0 && t < (2 * NORMAL_HALF) as f64) {
        return if z > 0.0 { (1.0, 0.0) } else { (0.0, 0.0) };
    }
    // `t` is in `0..2 * NORMAL_HALF`: through `i32`, one instruction each way (`f64 ->
    // usize` and back are several without AVX-512).
    let i = t as i32;
    let f = t - f64::from(i);
    let i = i as usize;
    let [c, d, dc, dd] = table[i];
    (c + f * dc, d + f * dd)
}

/// The standard normal CDF (Abramowitz and Stegun 7.1.26, error under 1e-7) and density.
fn normal_exact(z: f64) -> (f64, f64) {
    let e = (-0.5 * z * z).exp();
    let x = z.abs() * std::f64::consts::FRAC_1_SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let half_erfc = 0.5 * poly * e;
    let cdf = if z >= 0.0 { 1.0 - half_erfc } else { half_erfc };
    (cdf, e * 0.398_942_280_401_432_7)
}

/// Linear light -> sRGB (0..1).
#[must_use]
pub fn srgb(lin: f64) -> f64 {
    let l = lin.clamp(0.0, 1.0);
    if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Per code value, `1 / (d linear / d code)^2`, the slope taken no lower than at code 32
/// (below it the sensor clips and the slope of the sRGB curve means nothing).
fn code_weights() -> &'static [f64; 256] {
    static W: std::sync::OnceLock<[f64; 256]> = std::sync::OnceLock::new();
    W.get_or_init(|| {
        let lut = linear_lut();
        std::array::from_fn(|c| {
            let (lo, hi) = (c.saturating_sub(1), (c + 1).min(255));
            let slope = f64::from(lut[hi] - lut[lo]) / (hi - lo) as f64;
            let floor = f64::from(lut[33] - lut[31]) / 2.0;
            1.0 / slope.max(floor).powi(2)
        })
    })
}

fn inv2(m: [[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    (det.abs() > 1e-12 && det.is_finite()).then(|| {
        [
            [m[1][1] / det, -m[0][1] / det],
            [-m[1][0] / det, m[0][0] / det],
        ]
    })
}

fn mul2(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_cdf_and_its_derivatives() {
        let (c, d) = normal(0.0);
        assert!((c - 0.5).abs() < 1e-7 && (d - 0.398_942_28).abs() < 1e-7);
        assert!((normal(1.0).0 - 0.841_344_746).abs() < 1e-5);
        assert!((normal(-2.0).0 - 0.022_750_132).abs() < 1e-5);
        for k in -800..800 {
            let z = f64::from(k) / 97.0;
            let (c, d) = normal(z);
            let (ce, de) = normal_exact(z);
            assert!((c - ce).abs() < 1e-5 && (d - de).abs() < 2e-5, "{z}");
        }
        // d/dx and d/ds of the axis masses against finite differences.
        let (x, s) = (2.3, 0.6);
        let a = Axis::at(x, s, 6);
        let m = a.mass(0, 6);
        let h = 1e-3;
        let dx =
            (Axis::at(x + h, s, 6).mass(0, 6)[0] - Axis::at(x - h, s, 6).mass(0, 6)[0]) / (2.0 * h);
        let ds =
            (Axis::at(x, s + h, 6).mass(0, 6)[0] - Axis::at(x, s - h, 6).mass(0, 6)[0]) / (2.0 * h);
        assert!(
            (m[1] - dx).abs() < 1e-3 && (m[2] - ds).abs() < 1e-3,
            "{m:?} {dx} {ds}"
        );
    }

    #[test]
    fn affine_from_a_square_outline() {
        let c = [[10.0, 20.0], [22.0, 20.0], [22.0, 32.0], [10.0, 32.0]];
        let a = Affine::from_corners(&c, 6.0).unwrap();
        let q = a.apply([22.0 - a.origin[0], 32.0 - a.origin[1]]);
        assert!((q[0] - 6.0).abs() < 1e-12 && (q[1] - 6.0).abs() < 1e-12);
        let back = a.corners(6.0, 0.0).unwrap();
        for (b, c) in back.iter().zip(&c) {
            assert!((b[0] - c[0]).abs() < 1e-12 && (b[1] - c[1]).abs() < 1e-12);
        }
        assert!((a.scale() - 0.5).abs() < 1e-12);
    }
}
