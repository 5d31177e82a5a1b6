//! Fitting a marker's outline and the blur to its pixels, for a known code: the model of
//! `model` (`a + c W + e O` in linear light, blurred by `s` cells, through an affine
//! outline) by Levenberg-Marquardt over its ten parameters, the affine map (6), the blur
//! and the three levels, in weighted least squares (grey levels). Every pixel on the
//! marker and its quiet zone pulls on the outline, not only the outer edges: where blur
//! leaves the black border grey, the edges alone are biased by the cells next to them,
//! the whole pattern is not.

use crate::model::{Affine, Axis, MAX_BOUNDS, MAX_CELLS, Samples, with_side};

/// Most Levenberg-Marquardt evaluations.
const MAX_EVALUATIONS: usize = 8;
/// A step that moves no corner by more than this ends the fit, pixels (taken without
/// evaluating it when the blur and levels hardly change either): a tenth of the corners'
/// noise on blurred 11 px markers. From 0.005 px (and 0.002 below) the independent frames'
/// errors did not change (RMS heading and worst position to the thousandth, over 480
/// poses a case) and the tracker took 3-5 % less CPU.
pub const CONVERGED_PX: f64 = 1e-2;
/// [`CONVERGED_PX`] of a fit that [`polish`] refines after: it need only come within the
/// polish's reach (a Gauss-Newton step is all but exact from a tenth of a pixel). From
/// 0.01 px the independent frames' errors did not change (found counts, worst position,
/// heading RMS and worst to the thousandth over five sequences) with about 13 % fewer
/// evaluations of the model.
pub const CONVERGED_BEFORE_POLISH_PX: f64 = 0.1;
/// With [`CONVERGED_PX`], a step that changes the blur by less than this (cells) ...
const CONVERGED_BLUR_CELLS: f64 = 4e-3;
/// ... and each level by less than this fraction of the contrast ends the fit.
const CONVERGED_LEVELS: f64 = 4e-3;
/// Smallest blur, cells (a sharp frame still spreads an edge over its pixel).
const MIN_BLUR_CELLS: f64 = 0.05;

const PARAMS: usize = 10;

/// A fitted outline.
#[derive(Debug, Clone, Copy)]
pub struct Fit {
    pub to_cells: Affine,
    /// Blur, cells.
    pub blur_cells: f64,
    /// The fitted levels `[a, c, e]` (black, white - black, outside - black).
    pub levels: [f64; 3],
    /// The weighted residual sum of squares (grey levels squared) at the last evaluation.
    pub cost: f64,
}

/// The parameters: `[L00, L01, L10, L11, u0, u1, s, a, c, e]`.
type Params = [f64; PARAMS];

fn params_of(to_cells: &Affine, s: f64, levels: [f64; 3]) -> Params {
    let l = to_cells.l;
    [
        l[0][0],
        l[0][1],
        l[1][0],
        l[1][1],
        to_cells.u[0],
        to_cells.u[1],
        s,
        levels[0],
        levels[1],
        levels[2],
    ]
}

fn affine_of(p: &Params, origin: [f64; 2]) -> Affine {
    Affine {
        l: [[p[0], p[1]], [p[2], p[3]]],
        u: [p[4], p[5]],
        origin,
    }
}

/// Fits the outline `to_cells` and blur `s` (cells) of a marker of `n x n` bits whose
/// white data cells are `mask` (outline frame) to `samples`; `levels` are the starting
/// `[black, white - black]`; it ends when a step moves no corner by more than
/// `converged_px` ([`CONVERGED_PX`], or [`CONVERGED_BEFORE_POLISH_PX`] before a [`polish`]).
/// `None` if the fit diverges.
pub fn align(
    samples: &Samples,
    to_cells: &Affine,
    n: usize,
    mask: u64,
    s: f64,
    levels: [f64; 2],
    converged_px: f64,
) -> Option<Fit> {
    let cells = (n + 2) as f64;
    let origin = to_cells.origin;
    let mut p = params_of(to_cells, s, [levels[0], levels[1], 0.5 * levels[1]]);
    // The outside's level is unknown: start it from the levels' least squares.
    let (mut cost, mut jtj, mut jtr) = normal_equations(samples, &p, n, mask);
    let mut lambda = 1e-3;
    let white_cells = WhiteCells::of(mask, n);
    for evaluation in 0..MAX_EVALUATIONS {
        let mut a = jtj;
        for i in 0..PARAMS {
            a[i][i] += lambda * jtj[i][i].max(1e-12);
        }
        let Some(step) = solve(a, jtr) else {
            lambda *= 10.0;
            continue;
        };
        let mut q = p;
        for i in 0..PARAMS {
            q[i] += step[i];
        }
        q[6] = q[6].max(MIN_BLUR_CELLS);
        let before = affine_of(&p, origin).corners(cells, 0.0)?;
        let after = affine_of(&q, origin).corners(cells, 0.0)?;
        let moved = before
            .iter()
            .zip(&after)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .fold(0.0, f64::max);
        // A step this small (corners, blur and levels) is taken without evaluating the
        // cost after it (the most expensive part of a fit): it cannot make the fit worse
        // by anything that matters, and it ends the fit.
        let small = (q[6] - p[6]).abs() < CONVERGED_BLUR_CELLS
            && (7..PARAMS).all(|i| (q[i] - p[i]).abs() < CONVERGED_LEVELS * p[8].abs());
        if moved < converged_px && small {
            p = q;
            break;
        }
        // A step that ends the fit if it is taken (or the last) needs only its cost: the
        // normal equations after it would not be used.
        let (c2, jtj2, jtr2) = if moved < converged_px || evaluation + 1 == MAX_EVALUATIONS {
            (cost_at(samples, &q, n, &white_cells), jtj, jtr)
        } else {
            normal_equations(samples, &q, n, mask)
        };
        if c2 < cost {
            (p, cost, jtj, jtr) = (q, c2, jtj2, jtr2);
            lambda = (lambda * 0.3).max(1e-7);
            if moved < converged_px {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e6 {
                break;
            }
        }
    }
    let to_cells = affine_of(&p, origin);
    let sane = p.iter().all(|v| v.is_finite()) && to_cells.scale() > 0.0;
    sane.then_some(Fit {
        to_cells,
        blur_cells: p[6],
        levels: [p[7], p[8], p[9]],
        cost,
    })
}

/// The white data cells of a mask as `(column, row)`, in the mask's bit order (row-major):
/// found once a fit, not once a pixel (a bit's position and its division by `n` were a
/// fifth of a pixel's terms).
struct WhiteCells {
    at: [(u8, u8); MAX_CELLS * MAX_CELLS],
    len: usize,
}

impl WhiteCells {
    fn of(mask: u64, n: usize) -> WhiteCells {
        let mut out = WhiteCells {
            at: [(0, 0); MAX_CELLS * MAX_CELLS],
            len: 0,
        };
        let mut m = mask;
        while m != 0 && out.len < out.at.len() {
            let bit = m.trailing_zeros() as usize;
            m &= m - 1;
            out.at[out.len] = ((bit % n) as u8, (bit / n) as u8);
            out.len += 1;
        }
        out
    }

    fn iter(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.at[..self.len]
            .iter()
            .map(|&(c, r)| (usize::from(c), usize::from(r)))
    }
}

/// The model's terms at one pixel: `[W, dW/dqx, dW/dqy, dW/ds]` and the same of `O`
/// (`at`: the pixel relative to the outline's origin; `white`: the mask's cells of an
/// `n x n` code); `axes` is room for the two axes, kept from pixel to pixel.
#[inline(always)]
fn pixel_terms(
    p: &Params,
    at: [f64; 2],
    n: usize,
    white_cells: &WhiteCells,
    axes: &mut [Axis; 2],
) -> ([f64; 4], [f64; 4]) {
    let cells = n + 2;
    let top = cells as i32;
    let s = p[6];
    let q = [
        p[0] * at[0] + p[1] * at[1] + p[4],
        p[2] * at[0] + p[3] * at[1] + p[5],
    ];
    let [ax, ay] = axes;
    ax.set(q[0], s, cells);
    ay.set(q[1], s, cells);
    // [value, d/dq (own axis), d/ds] per axis.
    let (qx, qy) = (ax.mass(-1, top + 1), ay.mass(-1, top + 1));
    let (mx, my) = (ax.mass(0, top), ay.mass(0, top));
    let mut white = [
        qx[0] * qy[0] - mx[0] * my[0],
        qx[1] * qy[0] - mx[1] * my[0],
        qx[0] * qy[1] - mx[0] * my[1],
        qx[2] * qy[0] + qx[0] * qy[2] - mx[2] * my[0] - mx[0] * my[2],
    ];
    // Each data column's and row's mass once a pixel, not once a white cell.
    let mut cols = [[0.0; 3]; MAX_CELLS];
    let mut rows = [[0.0; 3]; MAX_CELLS];
    for i in 0..n {
        cols[i] = ax.mass(i as i32 + 1, i as i32 + 2);
        rows[i] = ay.mass(i as i32 + 1, i as i32 + 2);
    }
    for (c, r) in white_cells.iter() {
        let (dx, dy) = (cols[c], rows[r]);
        white[0] += dx[0] * dy[0];
        white[1] += dx[1] * dy[0];
        white[2] += dx[0] * dy[1];
        white[3] += dx[2] * dy[0] + dx[0] * dy[2];
    }
    let outside = [
        1.0 - qx[0] * qy[0],
        -qx[1] * qy[0],
        -qx[0] * qy[1],
        -(qx[2] * qy[0] + qx[0] * qy[2]),
    ];
    (white, outside)
}

/// One pixel's residual and gradient (`d model / d params`) from its terms.
#[inline(always)]
fn residual_and_gradient(
    p: &Params,
    at: [f64; 2],
    y: f64,
    white: &[f64; 4],
    outside: &[f64; 4],
) -> (f64, Params) {
    let (a, c, e) = (p[7], p[8], p[9]);
    let model = a + c * white[0] + e * outside[0];
    let dm_dx = c * white[1] + e * outside[1];
    let dm_dy = c * white[2] + e * outside[2];
    let g: Params = [
        dm_dx * at[0],
        dm_dx * at[1],
        dm_dy * at[0],
        dm_dy * at[1],
        dm_dx,
        dm_dy,
        c * white[3] + e * outside[3],
        1.0,
        white[0],
        outside[0],
    ];
    (y - model, g)
}

/// Adds one pixel's weighted terms to `J^T W J` (upper triangle) and `J^T W r`.
#[inline(always)]
fn add_normal(
    jtj: &mut [[f64; PARAMS]; PARAMS],
    jtr: &mut [f64; PARAMS],
    w: f64,
    r: f64,
    g: &Params,
) {
    for i in 0..PARAMS {
        let wg = w * g[i];
        jtr[i] += wg * r;
        // Slices of one length: the loop runs two entries an instruction.
        for (a, gj) in jtj[i][i..].iter_mut().zip(&g[i..]) {
            *a += wg * gj;
        }
    }
}

/// The lower triangle of `jtj` from its upper one.
fn mirror(jtj: &mut [[f64; PARAMS]; PARAMS]) {
    let upper = *jtj;
    for (i, row) in jtj.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate().take(i) {
            *v = upper[j][i];
        }
    }
}

/// The weighted cost and Gauss-Newton's `J^T W J` and `J^T W r` at `p`.
fn normal_equations(
    samples: &Samples,
    p: &Params,
    n: usize,
    mask: u64,
) -> (f64, [[f64; PARAMS]; PARAMS], [f64; PARAMS]) {
    with_side!(n, side => normal_equations_of(samples, p, side, mask))
}

#[inline(always)]
fn normal_equations_of(
    samples: &Samples,
    p: &Params,
    n: usize,
    mask: u64,
) -> (f64, [[f64; PARAMS]; PARAMS], [f64; PARAMS]) {
    let mut jtj = [[0.0; PARAMS]; PARAMS];
    let mut jtr = [0.0; PARAMS];
    let mut cost = 0.0;
    let mut axes = [Axis::new(), Axis::new()];
    let white_cells = WhiteCells::of(mask, n);
    for (y, w, at) in samples.iter() {
        let (white, outside) = pixel_terms(p, at, n, &white_cells, &mut axes);
        let (r, g) = residual_and_gradient(p, at, y, &white, &outside);
        cost += w * r * r;
        add_normal(&mut jtj, &mut jtr, w, r, &g);
    }
    mirror(&mut jtj);
    (cost, jtj, jtr)
}

/// The weighted cost at `p` alone, as [`normal_equations`] sums it (the same value: the
/// model from the same CDFs, without the derivatives or the normal equations).
fn cost_at(samples: &Samples, p: &Params, n: usize, white_cells: &WhiteCells) -> f64 {
    with_side!(n, side => cost_at_of(samples, p, side, white_cells))
}

#[inline(always)]
fn cost_at_of(samples: &Samples, p: &Params, n: usize, white_cells: &WhiteCells) -> f64 {
    let cells = n + 2;
    let top = cells + 1;
    let (s, (a, c, e)) = (p[6], (p[7], p[8], p[9]));
    let mut axes = [[0.0; MAX_BOUNDS]; 2];
    let mut cost = 0.0;
    for (y, w, at) in samples.iter() {
        let q = [
            p[0] * at[0] + p[1] * at[1] + p[4],
            p[2] * at[0] + p[3] * at[1] + p[5],
        ];
        let [ax, ay] = &mut axes;
        Axis::cdf_into(ax, q[0], s, cells);
        Axis::cdf_into(ay, q[1], s, cells);
        // Boundary b at index b + 1 ([`Axis::mass`]).
        let (qx, qy) = (ax[top + 1] - ax[0], ay[top + 1] - ay[0]);
        let (mx, my) = (ax[top] - ax[1], ay[top] - ay[1]);
        let mut white = qx * qy - mx * my;
        for (col, row) in white_cells.iter() {
            white += (ax[col + 3] - ax[col + 2]) * (ay[row + 3] - ay[row + 2]);
        }
        let outside = 1.0 - qx * qy;
        let model = a + c * white + e * outside;
        let r = y - model;
        cost += w * r * r;
    }
    cost
}

/// Most a polish may move a corner of the fit it starts from, pixels: it starts from a
/// converged fit, and moves corners by a few hundredths of a pixel.
const POLISH_MAX_MOVE_PX: f64 = 0.5;

/// A fit refined on wider `samples` (the quiet zone whole and beyond: its outer edge, the
/// longest edge of the marker's pattern, pulls on the outline too) from `fit`, converged
/// on a narrower set: the levels solved for at `fit`'s outline and blur (least squares,
/// linear: the outside's level is hardly seen by the narrower set), then one Gauss-Newton
/// step of every parameter. `cost` is the weighted residual sum of squares before the
/// step (at `fit`'s outline with the solved levels), for the caller to judge whether the
/// wider pixels are the model's (a quiet zone with something else in it is not). `None`
/// if the step is singular, not finite or moves a corner by more than
/// [`POLISH_MAX_MOVE_PX`].
pub fn polish(samples: &Samples, fit: &Fit, n: usize, mask: u64) -> Option<Fit> {
    with_side!(n, side => polish_of(samples, fit, side, mask))
}

#[inline(always)]
fn polish_of(samples: &Samples, fit: &Fit, n: usize, mask: u64) -> Option<Fit> {
    let cells = (n + 2) as f64;
    let origin = fit.to_cells.origin;
    let mut p = params_of(&fit.to_cells, fit.blur_cells, fit.levels);
    // The terms once a pixel; the levels' least squares from them.
    let mut terms = Vec::with_capacity(samples.values.len());
    let (mut ata, mut atb) = ([[0.0; 3]; 3], [0.0; 3]);
    let mut axes = [Axis::new(), Axis::new()];
    let white_cells = WhiteCells::of(mask, n);
    for (y, w, at) in samples.iter() {
        let (white, outside) = pixel_terms(&p, at, n, &white_cells, &mut axes);
        let g = [1.0, white[0], outside[0]];
        for i in 0..3 {
            atb[i] += w * g[i] * y;
            for j in i..3 {
                ata[i][j] += w * g[i] * g[j];
            }
        }
        terms.push((white, outside));
    }
    let levels = solve3(ata, atb)?;
    p[7..10].copy_from_slice(&levels);
    let mut jtj = [[0.0; PARAMS]; PARAMS];
    let mut jtr = [0.0; PARAMS];
    let mut cost = 0.0;
    for ((y, w, at), (white, outside)) in samples.iter().zip(&terms) {
        let (r, g) = residual_and_gradient(&p, at, y, white, outside);
        cost += w * r * r;
        add_normal(&mut jtj, &mut jtr, w, r, &g);
    }
    mirror(&mut jtj);
    // Gauss-Newton, damped by a millionth (as Levenberg-Marquardt's least damping).
    for (i, row) in jtj.iter_mut().enumerate() {
        row[i] += 1e-6 * row[i].max(1e-12);
    }
    let step = solve(jtj, jtr)?;
    let mut q = p;
    for i in 0..PARAMS {
        q[i] += step[i];
    }
    q[6] = q[6].max(MIN_BLUR_CELLS);
    let before = fit.to_cells.corners(cells, 0.0)?;
    let to_cells = affine_of(&q, origin);
    let after = to_cells.corners(cells, 0.0)?;
    let moved = before
        .iter()
        .zip(&after)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .fold(0.0, f64::max);
    let sane = q.iter().all(|v| v.is_finite()) && to_cells.scale() > 0.0;
    (sane && moved <= POLISH_MAX_MOVE_PX).then_some(Fit {
        to_cells,
        blur_cells: q[6],
        levels: [q[7], q[8], q[9]],
        cost,
    })
}

/// The symmetric 3 x 3 system `a x = b` (upper triangle of `a` given), by Cholesky; `None`
/// if not positive definite.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let l00 = a[0][0].sqrt();
    let l10 = a[0][1] / l00;
    let l20 = a[0][2] / l00;
    let d1 = a[1][1] - l10 * l10;
    let l11 = d1.sqrt();
    let l21 = (a[1][2] - l20 * l10) / l11;
    let d2 = a[2][2] - l20 * l20 - l21 * l21;
    let l22 = d2.sqrt();
    if !(a[0][0] > 0.0 && d1 > 1e-12 * a[1][1] && d2 > 1e-12 * a[2][2]) {
        return None;
    }
    let y0 = b[0] / l00;
    let y1 = (b[1] - l10 * y0) / l11;
    let y2 = (b[2] - l20 * y0 - l21 * y1) / l22;
    let x2 = y2 / l22;
    let x1 = (y1 - l21 * x2) / l11;
    let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
    let x = [x0, x1, x2];
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Gaussian elimination with partial pivoting; `None` if singular.
fn solve(mut a: [[f64; PARAMS]; PARAMS], mut b: [f64; PARAMS]) -> Option<[f64; PARAMS]> {
    for col in 0..PARAMS {
        let pivot = (col..PARAMS).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 || !a[pivot][col].is_finite() {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..PARAMS {
            let f = a[row][col] / a[col][col];
            if f == 0.0 {
                continue;
            }
            let pivot_row = a[col];
            for (x, p) in a[row].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; PARAMS];
    for row in (0..PARAMS).rev() {
        let tail: f64 = (row + 1..PARAMS).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}
