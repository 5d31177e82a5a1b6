//! A second reading of the quadrilaterals OpenCV rejected, on refined corners.
//!
//! At 12 px a marker's cells are 2 px, and OpenCV 4.6 reads the bits through corners
//! that are only good to half a pixel: about one marker in ten is rejected although its
//! outline was found (OpenCV returns those outlines as rejected candidates). Here each
//! rejected outline gets the sub-pixel corners of `refine`, then the 6 x 6 cells are
//! sampled at their centres (in linear light), split at the middle of the darkest and
//! brightest cell, and the 4 x 4 data bits are matched against OpenCV's own dictionary in
//! all four rotations, with OpenCV's tolerance (the dictionary's `maxCorrectionBits`) and
//! a black border (at most [`MAX_BORDER_ERRORS`] white border cells). When blur leaves
//! cells between black and white, a soft reading fits each nearby code's blurred pattern
//! to the cell values instead (see [`Codes::soft_read`]).

use opencv::aruco;
use opencv::core::Ptr;
use opencv::prelude::*;

use crate::error::Result;
use crate::geometry::Homography;
use crate::refine::GrayView;

/// White cells tolerated in a marker's black border ring.
const MAX_BORDER_ERRORS: u32 = 1;
/// Least difference between the brightest and darkest cell (linear light).
const MIN_CONTRAST: f32 = 0.15;

/// A dictionary's codes as bit masks (row-major, first bit most significant, 1 = white).
pub struct Codes {
    side_bits: usize,
    codes: Vec<u64>,
    max_correction_bits: u32,
}

impl Codes {
    pub fn of(dict: &Ptr<aruco::Dictionary>) -> Result<Codes> {
        let side_bits = dict.marker_size() as usize;
        let bytes = dict.bytes_list();
        let mut codes = Vec::with_capacity(bytes.rows() as usize);
        for id in 0..bytes.rows() {
            let row = bytes.row(id)?;
            let bits = aruco::Dictionary::get_bits_from_byte_list(&row, side_bits as i32)?;
            let mut code = 0u64;
            for r in 0..side_bits as i32 {
                for c in 0..side_bits as i32 {
                    code = code << 1 | u64::from(*bits.at_2d::<u8>(r, c)? != 0);
                }
            }
            codes.push(code);
        }
        Ok(Codes {
            side_bits,
            codes,
            max_correction_bits: dict.max_correction_bits().max(0) as u32,
        })
    }

    /// The id of a marker whose outline (any of the four starting corners, in the
    /// outline's clockwise order) is `corners_px`, with the corners reordered so that the
    /// first is the marker image's top-left; `None` if it is no marker of this dictionary.
    pub fn read(
        &self,
        img: &GrayView<'_>,
        corners_px: &[[f64; 2]; 4],
    ) -> Option<(u32, [[f64; 2]; 4])> {
        let cells = self.side_bits + 2;
        let unit = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let to_image = Homography::fit(&unit, corners_px)?;
        // Mean of 3 x 3 samples in the middle half of each cell.
        let mut values = vec![0.0f32; cells * cells];
        for r in 0..cells {
            for c in 0..cells {
                let mut acc = 0.0;
                for sy in 0..3 {
                    for sx in 0..3 {
                        let u = (c as f64 + 0.25 + 0.25 * f64::from(sx)) / cells as f64;
                        let v = (r as f64 + 0.25 + 0.25 * f64::from(sy)) / cells as f64;
                        let p = to_image.apply([u, v])?;
                        acc += img.sample(p[0], p[1])?;
                    }
                }
                values[r * cells + c] = acc / 9.0;
            }
        }
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        if hi - lo < MIN_CONTRAST {
            return None;
        }
        let split = 0.5 * (lo + hi);
        let white = |r: usize, c: usize| values[r * cells + c] > split;
        let border_errors = (0..cells)
            .flat_map(|r| (0..cells).map(move |c| (r, c)))
            .filter(|&(r, c)| r == 0 || c == 0 || r == cells - 1 || c == cells - 1)
            .filter(|&(r, c)| white(r, c))
            .count() as u32;
        if border_errors > MAX_BORDER_ERRORS {
            return None;
        }
        let n = self.side_bits;
        let mut best: Option<(u32, u32, usize)> = None; // (distance, id, k)
        for k in 0..4 {
            let code = read_bits(n, k, white);
            for (id, want) in self.codes.iter().enumerate() {
                let d = (code ^ want).count_ones();
                if d <= self.max_correction_bits && best.is_none_or(|b| d < b.0) {
                    best = Some((d, id as u32, k));
                }
            }
        }
        let (id, k) = match best {
            Some((_, id, k)) => (id, k),
            None => self.soft_read(&values, lo, hi, &white)?,
        };
        let reordered = std::array::from_fn(|i| corners_px[(i + k) % 4]);
        Some((id, reordered))
    }

    /// When the cells are too blurred for a hard split: the code (and rotation) whose
    /// pattern, blurred by a one-parameter kernel (centre `1 - 4 s`, each side neighbour
    /// `s`, the quiet zone white around the border), best explains the cell values by least
    /// squares. Only codes within [`SOFT_MAX_BITS`] of the hard reading compete; the best
    /// must fit well and clearly better than the runner-up.
    fn soft_read(
        &self,
        values: &[f32],
        lo: f32,
        hi: f32,
        white: &dyn Fn(usize, usize) -> bool,
    ) -> Option<(u32, usize)> {
        let n = self.side_bits;
        let cells = n + 2;
        let norm: Vec<f64> = values
            .iter()
            .map(|v| f64::from((v - lo) / (hi - lo)))
            .collect();
        let mut fits: Vec<(f64, u32, usize)> = Vec::new();
        for k in 0..4 {
            let hard = read_bits(n, k, white);
            for (id, want) in self.codes.iter().enumerate() {
                if (hard ^ want).count_ones() > SOFT_MAX_BITS {
                    continue;
                }
                // The hypothesis on a grid with the quiet-zone ring: (cells + 2)^2.
                let g = cells + 2;
                let mut pattern = vec![1.0f64; g * g];
                for r in 0..cells {
                    for c in 0..cells {
                        pattern[(r + 1) * g + c + 1] = 0.0;
                    }
                }
                for r in 0..n {
                    for c in 0..n {
                        let bit = want >> (n * n - 1 - (r * n + c)) & 1;
                        let (rr, cc) = rotate(n, k, r, c);
                        pattern[(rr + 2) * g + cc + 2] = bit as f64;
                    }
                }
                let rms = BLUR_STEPS
                    .iter()
                    .map(|&s| fit_rms(&norm, &pattern, cells, s))
                    .fold(f64::INFINITY, f64::min);
                fits.push((rms, id as u32, k));
            }
        }
        fits.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (best, runner_up) = (fits.first()?, fits.get(1));
        let clear = runner_up.is_none_or(|r| r.0 > SOFT_MARGIN * best.0);
        (best.0 < SOFT_MAX_RMS && clear).then_some((best.1, best.2))
    }
}

/// Hard-read codes this far from the best soft fit still compete.
const SOFT_MAX_BITS: u32 = 4;
/// Blur kernel side weights tried.
const BLUR_STEPS: [f64; 5] = [0.0, 0.05, 0.1, 0.15, 0.2];
/// Largest RMS misfit (in units of the cell contrast) of an accepted soft reading.
const SOFT_MAX_RMS: f64 = 0.12;
/// The runner-up must misfit this many times more.
const SOFT_MARGIN: f64 = 1.5;

/// Data cell `(r, c)` of a marker read with corner `k` as its top-left -> the cell of
/// the sampled grid (corner 0 at the top-left).
fn rotate(n: usize, k: usize, r: usize, c: usize) -> (usize, usize) {
    match k {
        0 => (r, c),
        1 => (c, n - 1 - r),
        2 => (n - 1 - r, n - 1 - c),
        _ => (n - 1 - c, r),
    }
}

/// The data bits read with corner `k` as the top-left (row-major, first bit most
/// significant); `white(r, c)` is the sampled grid, border included.
fn read_bits(n: usize, k: usize, white: impl Fn(usize, usize) -> bool) -> u64 {
    let mut code = 0u64;
    for r in 0..n {
        for c in 0..n {
            let (rr, cc) = rotate(n, k, r, c);
            code = code << 1 | u64::from(white(rr + 1, cc + 1));
        }
    }
    code
}

/// RMS residual of `values ~ a + b (K_s * pattern)` over the `cells x cells` marker,
/// `pattern` on the grid with a one-cell ring around it.
fn fit_rms(values: &[f64], pattern: &[f64], cells: usize, s: f64) -> f64 {
    let g = cells + 2;
    let m = (cells * cells) as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    let mut pred = Vec::with_capacity(cells * cells);
    for r in 0..cells {
        for c in 0..cells {
            let at = |dr: isize, dc: isize| {
                pattern[((r + 1) as isize + dr) as usize * g + ((c + 1) as isize + dc) as usize]
            };
            let x = (1.0 - 4.0 * s) * at(0, 0) + s * (at(-1, 0) + at(1, 0) + at(0, -1) + at(0, 1));
            let y = values[r * cells + c];
            pred.push(x);
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
    }
    let var = sxx - sx * sx / m;
    if var <= 1e-12 {
        return f64::INFINITY;
    }
    let b = (sxy - sx * sy / m) / var;
    if b <= 0.0 {
        return f64::INFINITY;
    }
    let a = (sy - b * sx) / m;
    let sq: f64 = pred
        .iter()
        .zip(values)
        .map(|(x, y)| (y - a - b * x).powi(2))
        .sum();
    (sq / m).sqrt()
}
