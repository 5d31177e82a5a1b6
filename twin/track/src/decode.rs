//! Reading a marker's id from its pixels by a model of the blurred marker (`model`),
//! robust where the cells are 2 px and blur leaves them grey.
//!
//! Every hypothesis, a code of the dictionary in one of four rotations, predicts the
//! pixels as `a + c W + e O` (see `model`); `W = W0 + sum_d bit_d F_d` is linear in the
//! code's bits, so the weighted least-squares sums are accumulated once per candidate and
//! blur (`W0`, `F_d`, `O` and the pixels, with `1` and `O` projected out), and each of the
//! `4 x len` hypotheses then costs a few dozen additions. A reading is:
//!
//! 1. rank the hypotheses on the outline as found, at one blur, in linear light and in
//!    code values (one pass over the pixels for both); keep the best and its domain;
//! 2. fit the outline and the blur to the pixels under that hypothesis (`align`);
//! 3. rank again on the fitted outline and blur, on every pixel; if another hypothesis
//!    now wins, fit that one (at most twice).
//!
//! The winner is accepted if it explains the pixels well (weighted RMS residual under
//! [`MAX_RELATIVE_RMS`] of its contrast, both in grey levels) and clearly better than every
//! other id or rotation (by [`MIN_MARGIN`] in residual sum of squares, each side
//! regularised by a noise floor).

use opencv::aruco;
use opencv::core::Ptr;
use opencv::prelude::*;
use std::sync::Mutex;

use crate::align::{CONVERGED_BEFORE_POLISH_PX, CONVERGED_PX, Fit, align, polish};
use crate::error::Result;
use crate::geometry::Homography;
use crate::model::{Affine, Axis, Domain, MAX_BOUNDS, MAX_CELLS, Samples};
use crate::refine::GrayView;

/// Blur of the first ranking, before the fit, pixels (the effective sigma of a sharp
/// frame, lens blur with the pixel's own area, is about 0.3 px; of one blurred by 1 px,
/// 1.04 px).
const FIRST_BLUR_PX: f64 = 0.8;
/// A candidate whose best first reading misfits by more than this (RMS over contrast) is
/// no marker, or not this outline of one: not fitted.
const FIRST_MAX_RELATIVE_RMS: f64 = 0.3;
/// Largest weighted RMS residual of an accepted reading, as a fraction of its contrast.
/// Right readings of OpenCV-drawn markers fit to 0.07 at most (clean, blurred or noisy);
/// twin-render's markers (its own antialiasing, not a Gaussian) to 0.09-0.14. Wrong ids
/// and rotations are told apart by [`MIN_MARGIN`], not by this.
pub const MAX_RELATIVE_RMS: f64 = 0.2;
/// The runner-up's residual sum of squares must be this many times the winner's.
pub const MIN_MARGIN: f64 = 3.0;
/// Residual RMS expected of a right reading, as a fraction of the contrast, added to both
/// sides of the margin test (so that clean frames are not judged on rounding).
const FLOOR_RELATIVE_RMS: f64 = 0.03;
/// Least contrast (grey levels) between the white and the black of a reading.
const MIN_CONTRAST: f64 = 25.0;
/// Least difference between the brightest and the darkest cell of a sharp reading
/// (linear light).
const SHARP_MIN_CONTRAST: f32 = 0.15;
/// Least distance of every cell of a sharp reading from the split, as a fraction of the
/// contrast: grey cells (blur, noise) are left to the model.
pub const SHARP_MIN_SEPARATION: f32 = 0.2;
/// How far into the quiet zone pixels are used by a reading ([`Codes::read`]), cells.
pub const SAMPLE_MARGIN_CELLS: f64 = 0.5;
/// How far out pixels are used by a reading's last refinement of its outline
/// ([`Codes::read`], `align::polish`), cells: the quiet zone whole (one cell) and half a
/// cell of what is around it, so that the quiet zone's outer edge (the sticker's edge,
/// two cells longer a side than the marker's own) pulls on the outline too. Under blur
/// 1 px with noise 4 it took the independent frames' heading RMS (no prior, 480 poses a
/// sequence) from 0.28-0.31 to 0.17 degrees and the worst from 1.2-1.85 to under 0.6.
pub const POLISH_MARGIN_CELLS: f64 = 1.5;
/// A polish is kept only if its wider pixels fit the model about as well as the reading's
/// own (RMS residual at most this many times the reading's, each no lower than
/// [`FLOOR_RELATIVE_RMS`] of the contrast): a quiet zone with something else in it (a
/// marker's neighbour, a sticker cut short) is left to the reading's fit.
const POLISH_MAX_RMS_RATIO: f64 = 1.5;
/// How far into the quiet zone pixels are used by a follow ([`Codes::follow`]), cells:
/// nearly all of it, so that its outer edge (the white margin against whatever is around
/// it, longer than the marker's own) pulls on the outline too. From half a cell to 0.9 the
/// heading's RMS error of the tracked independent frames (blur 1 px, noise 4) fell from
/// 0.28 to 0.25 degrees, the worst of 480 from 1.27 to 0.89. A reading, from an outline
/// OpenCV found, keeps half a cell: with 0.9 one marker of 80 in the independent frames
/// test was not read.
pub const FOLLOW_MARGIN_CELLS: f64 = 0.9;

/// A dictionary's codes, each in its four rotations as masks of the outline's data cells.
pub struct Codes {
    side_bits: usize,
    /// `rotated[id][k]`: the data cells (row-major in the outline's frame, bit `r n + c`)
    /// that are white when the outline's corner `k` is the marker's top-left.
    rotated: Vec<[u64; 4]>,
    /// Ranking sums kept from one reading to the next ([`Codes::stats`]): a new [`Stats`]
    /// is some 40 kB of tables to allocate and zero, about 3 % of a first frame's
    /// instructions at two a reading.
    spare: Mutex<Vec<Stats>>,
}

/// Most [`Stats`] kept in [`Codes::spare`] (a reading uses two at once).
const SPARE_STATS: usize = 4;

/// A [`Stats`] lent by [`Codes::stats`], handed back when dropped.
struct Lent<'a> {
    spare: &'a Mutex<Vec<Stats>>,
    stats: Option<Stats>,
}

impl std::ops::Deref for Lent<'_> {
    type Target = Stats;
    fn deref(&self) -> &Stats {
        self.stats.as_ref().expect("a lent Stats until dropped")
    }
}

impl std::ops::DerefMut for Lent<'_> {
    fn deref_mut(&mut self) -> &mut Stats {
        self.stats.as_mut().expect("a lent Stats until dropped")
    }
}

impl Drop for Lent<'_> {
    fn drop(&mut self) {
        if let (Some(stats), Ok(mut spare)) = (self.stats.take(), self.spare.lock())
            && spare.len() < SPARE_STATS
        {
            spare.push(stats);
        }
    }
}

/// What [`Codes::read`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    pub id: u32,
    /// The fitted outline, reordered so that the first corner is the marker's top-left.
    pub corners_px: [[f64; 2]; 4],
    /// Weighted RMS residual over the contrast.
    pub relative_rms: f64,
    /// Runner-up's over the winner's residual (regularised); `None` for a follow that was
    /// not ranked ([`Codes::follow`] with `verify` false).
    pub margin: Option<f64>,
    /// The fitted blur, pixels.
    pub blur_px: f64,
    /// What the model fitted, to follow the marker in the next frame ([`Codes::follow`]).
    pub hint: Hint,
}

/// A reading's model, the start of the next frame's fit: the domain, the blur and the
/// levels `[black, white - black]` in that domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hint {
    pub domain: Domain,
    pub blur_px: f64,
    pub levels: [f64; 2],
    /// The relative RMS residual of the last reading ranked against every code (a
    /// [`Codes::read`], or a [`Codes::follow`] with `verify`): an unranked follow must
    /// fit about as well ([`MAX_RMS_JUMP`]).
    pub ranked_relative_rms: f64,
}

/// An unranked follow ([`Codes::follow`] without `verify`) is accepted only if its relative
/// RMS residual is at most this many times the last ranked reading's (each taken no lower
/// than [`FLOOR_RELATIVE_RMS`]); otherwise it is ranked as a verified one is. Right
/// follows of the independent frames stay at 0.03-0.035 from frame to frame; a marker
/// hidden, swapped or misfitted leaves whole cells unexplained under the model of its
/// old code (the swap test: rejected by [`MAX_RELATIVE_RMS`] already).
pub const MAX_RMS_JUMP: f64 = 1.5;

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
        Ok(Codes::from_codes(side_bits, &codes))
    }

    /// Cells a side, the border included.
    pub fn cells(&self) -> usize {
        self.side_bits + 2
    }

    /// Codes as row-major bit masks (first bit most significant, 1 = white).
    pub fn from_codes(side_bits: usize, codes: &[u64]) -> Codes {
        let n = side_bits;
        let rotated = codes
            .iter()
            .map(|&code| {
                std::array::from_fn(|k| {
                    let mut mask = 0u64;
                    for r in 0..n {
                        for c in 0..n {
                            if code >> (n * n - 1 - (r * n + c)) & 1 == 1 {
                                let (rr, cc) = rotate(n, k, r, c);
                                mask |= 1 << (rr * n + cc);
                            }
                        }
                    }
                    mask
                })
            })
            .collect();
        Codes {
            side_bits,
            rotated,
            spare: Mutex::new(Vec::new()),
        }
    }

    /// Ranking sums for a code of this dictionary: a spare one (every sum is reset or
    /// overwritten before it is read: `Stats::accumulate` starts from `Stats::reset`, and
    /// `Stats::finish` writes every projection and table entry it reads) or a new one.
    fn stats(&self) -> Lent<'_> {
        let bits = self.side_bits * self.side_bits;
        let kept = self
            .spare
            .lock()
            .ok()
            .and_then(|mut spare| spare.pop())
            .filter(|s| s.bits == bits);
        Lent {
            spare: &self.spare,
            stats: Some(kept.unwrap_or_else(|| Stats::new(bits))),
        }
    }

    /// The quick reading of a sharp marker, tried before the model: the cells sampled in
    /// their middle (3 x 3 samples in the middle half, linear light) through the outline
    /// `corners_px`, split halfway between the darkest and the brightest cell. It reads
    /// only when every cell is clearly on one side ([`SHARP_MIN_SEPARATION`] of the
    /// contrast), the border is black and the data cells are exactly one code in one
    /// rotation; the id and the outline reordered so that its first corner is the
    /// marker's top-left. Anything less clear is left to [`Codes::read`]. It costs about
    /// a hundredth of the model's fit.
    pub fn read_sharp(
        &self,
        img: &GrayView<'_>,
        corners_px: &[[f64; 2]; 4],
    ) -> Option<(u32, [[f64; 2]; 4])> {
        let n = self.side_bits;
        let cells = n + 2;
        let unit = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let to_image = Homography::fit(&unit, corners_px)?;
        let mut values = [0.0f32; MAX_CELLS * MAX_CELLS];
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
        let values = &values[..cells * cells];
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        if hi - lo < SHARP_MIN_CONTRAST {
            return None;
        }
        let split = 0.5 * (lo + hi);
        if values
            .iter()
            .any(|v| (v - split).abs() < SHARP_MIN_SEPARATION * (hi - lo))
        {
            return None;
        }
        let white = |r: usize, c: usize| values[r * cells + c] > split;
        let border_white = (0..cells)
            .any(|i| white(0, i) || white(cells - 1, i) || white(i, 0) || white(i, cells - 1));
        if border_white {
            return None;
        }
        let mut mask = 0u64;
        for r in 0..n {
            for c in 0..n {
                if white(r + 1, c + 1) {
                    mask |= 1 << (r * n + c);
                }
            }
        }
        let (id, k) = self.rotated.iter().enumerate().find_map(|(id, masks)| {
            let k = masks.iter().position(|&m| m == mask)?;
            Some((id as u32, k))
        })?;
        Some((id, std::array::from_fn(|i| corners_px[(i + k) % 4])))
    }

    /// The marker whose outline (any of the four starting corners, in the outline's
    /// clockwise order) is near `corners_px`, with the fitted outline; `None` if no code
    /// explains the pixels well and clearly better than the rest.
    pub fn read(&self, img: &GrayView<'_>, corners_px: &[[f64; 2]; 4]) -> Option<Reading> {
        let n = self.side_bits;
        let cells = n + 2;
        let start = Affine::from_corners(corners_px, cells as f64)?;
        let gathered = Samples::gather(img, &start, cells as f64, SAMPLE_MARGIN_CELLS)?;
        let mut stats = self.stats();
        let s = FIRST_BLUR_PX * start.scale();
        // The domain whose best first reading fits better. `gather` is in linear light: the
        // code values are a second copy; both domains' sums in one pass over the pixels.
        let code = gathered.in_domain(Domain::Code);
        let mut code_stats = self.stats();
        stats.accumulate_both(&mut code_stats, &gathered, &code, &start, n, s);
        let ranks = [self.rank(&stats), self.rank(&code_stats)];
        let mut first: Option<(Samples, Ranking, f64)> = None;
        for (samples, rank) in [gathered, code].into_iter().zip(ranks) {
            let Some((_, relative_rms)) = relative_fit(&samples, &rank.best) else {
                continue;
            };
            if first.as_ref().is_none_or(|f| relative_rms < f.2) {
                first = Some((samples, rank, relative_rms));
            }
        }
        let (samples, rank, relative_rms) = first?;
        if relative_rms > FIRST_MAX_RELATIVE_RMS {
            return None;
        }
        // Fitted to within the polish's reach: the polish ends the fit.
        let coarse = CONVERGED_BEFORE_POLISH_PX;
        let mut fit = align(
            &samples,
            &start,
            n,
            rank.best.mask,
            s,
            rank.best.levels,
            coarse,
        )?;
        let mut tried = rank.best.mask;
        let mut rank = Ranking::default();
        for _ in 0..2 {
            stats.accumulate(&samples, &fit.to_cells, n, fit.blur_cells);
            rank = self.rank(&stats);
            if rank.best.mask == tried {
                break;
            }
            tried = rank.best.mask;
            fit = align(
                &samples,
                &fit.to_cells,
                n,
                tried,
                fit.blur_cells,
                rank.best.levels,
                coarse,
            )?;
        }
        let reading = self.accept(&samples, &fit, &rank, cells as f64)?;
        Some(self.polished(img, reading, &samples, &fit, rank.best))
    }

    /// `reading` with its outline refined on the pixels out to [`POLISH_MARGIN_CELLS`]
    /// (`align::polish` from the reading's fit, `best` its hypothesis, fitted to
    /// `CONVERGED_BEFORE_POLISH_PX`), where they fit the model about as well as the
    /// reading's own ([`POLISH_MAX_RMS_RATIO`]); else its fit carried on to
    /// `CONVERGED_PX` on the reading's own pixels.
    fn polished(
        &self,
        img: &GrayView<'_>,
        reading: Reading,
        samples: &Samples,
        fit: &Fit,
        best: Hypothesis,
    ) -> Reading {
        let n = self.side_bits;
        let cells = (n + 2) as f64;
        let polished = Samples::gather(img, &fit.to_cells, cells, POLISH_MARGIN_CELLS)
            .map(|wide| match samples.domain {
                Domain::Linear => wide,
                d => wide.in_domain(d),
            })
            .and_then(|wide| {
                let p = polish(&wide, fit, n, best.mask)?;
                let contrast = (samples.domain.to_code(fit.levels[0] + fit.levels[1])
                    - samples.domain.to_code(fit.levels[0]))
                .abs();
                let floor = FLOOR_RELATIVE_RMS * contrast;
                let rms = |cost: f64, count: usize| (cost / count as f64).sqrt().max(floor);
                let fits = rms(p.cost, wide.values.len())
                    <= POLISH_MAX_RMS_RATIO * rms(fit.cost, samples.values.len());
                fits.then_some(p)
            });
        // Not polished: the reading's fit converged as a fit without a polish is.
        let outline = match polished {
            Some(p) => p.to_cells.corners(cells, 0.0),
            None => align(
                samples,
                &fit.to_cells,
                n,
                best.mask,
                fit.blur_cells,
                [fit.levels[0], fit.levels[1]],
                CONVERGED_PX,
            )
            .and_then(|f| f.to_cells.corners(cells, 0.0)),
        };
        let Some(outline) = outline else {
            return reading;
        };
        Reading {
            corners_px: std::array::from_fn(|i| outline[(i + best.k) % 4]),
            ..reading
        }
    }

    /// Follows marker `id` from the previous frame: its pattern (corner 0 of
    /// `corners_px`, the predicted outline, is the marker's top-left) fitted to the pixels
    /// from there, outline and blur, starting from `hint` (the last frame's model, when
    /// there was one), with none of the ranking before the fit that [`Codes::read`]
    /// needs. With `verify` (or with no hint), the fit is then ranked against every code
    /// in every rotation and accepted as `read` accepts (explains the pixels, clearly
    /// better than the rest), and only as `id` the right way up: about a third of a
    /// reading's cost, and no OpenCV search. Without, the id is taken as followed if the
    /// fit explains the pixels (contrast, [`MAX_RELATIVE_RMS`]) about as well as the
    /// last ranked reading did ([`MAX_RMS_JUMP`]); one that does not is ranked after all.
    /// The ranking is about half of a follow's cost.
    pub fn follow(
        &self,
        img: &GrayView<'_>,
        id: u32,
        corners_px: &[[f64; 2]; 4],
        hint: Option<Hint>,
        verify: bool,
    ) -> Option<Reading> {
        let n = self.side_bits;
        let cells = n + 2;
        let mask = self.rotated.get(id as usize)?[0];
        let start = Affine::from_corners(corners_px, cells as f64)?;
        let gathered = Samples::gather(img, &start, cells as f64, FOLLOW_MARGIN_CELLS)?;
        let samples = match hint {
            Some(h) if h.domain != Domain::Linear => gathered.in_domain(h.domain),
            _ => gathered,
        };
        let s = hint.map_or(FIRST_BLUR_PX, |h| h.blur_px) * start.scale();
        let mut stats = self.stats();
        let levels = match hint {
            Some(h) => h.levels,
            None => {
                stats.accumulate(&samples, &start, n, s);
                stats.fit(mask)?.1
            }
        };
        let fit = align(&samples, &start, n, mask, s, levels, CONVERGED_PX)?;
        if let Some(h) = hint.filter(|_| !verify)
            && let Some(reading) = self.accept_unranked(&samples, &fit, id, &h, cells as f64)
        {
            return Some(reading);
        }
        stats.accumulate(&samples, &fit.to_cells, n, fit.blur_cells);
        let rank = self.rank(&stats);
        if rank.best.id != id || rank.best.k != 0 {
            return None;
        }
        self.accept(&samples, &fit, &rank, cells as f64)
    }

    /// An unranked follow's reading: the fit's own residual and levels, accepted if it
    /// explains the pixels and fits about as well as the last ranked reading (`hint`).
    fn accept_unranked(
        &self,
        samples: &Samples,
        fit: &Fit,
        id: u32,
        hint: &Hint,
        cells: f64,
    ) -> Option<Reading> {
        let [black, c, _] = fit.levels;
        let d = samples.domain;
        let contrast = d.to_code(black + c) - d.to_code(black);
        let count = samples.values.len() as f64;
        if !(contrast >= MIN_CONTRAST && fit.cost.is_finite()) {
            return None;
        }
        let relative_rms = (fit.cost / count).sqrt() / contrast;
        let floor = |r: f64| r.max(FLOOR_RELATIVE_RMS);
        let ok = relative_rms <= MAX_RELATIVE_RMS
            && floor(relative_rms) <= MAX_RMS_JUMP * floor(hint.ranked_relative_rms);
        let corners_px = fit.to_cells.corners(cells, 0.0)?;
        let blur_px = fit.blur_cells / fit.to_cells.scale();
        ok.then_some(Reading {
            id,
            corners_px,
            relative_rms,
            margin: None,
            blur_px,
            hint: Hint {
                domain: d,
                blur_px,
                levels: [black, c],
                ranked_relative_rms: hint.ranked_relative_rms,
            },
        })
    }

    fn accept(&self, samples: &Samples, fit: &Fit, rank: &Ranking, cells: f64) -> Option<Reading> {
        let best = rank.best;
        let (contrast, relative_rms) = relative_fit(samples, &best)?;
        let count = samples.values.len() as f64;
        let floor = count * (FLOOR_RELATIVE_RMS * contrast).powi(2);
        let margin = (rank.second + floor) / (best.rss + floor);
        let ok =
            contrast >= MIN_CONTRAST && relative_rms <= MAX_RELATIVE_RMS && margin >= MIN_MARGIN;
        let outline = fit.to_cells.corners(cells, 0.0)?;
        ok.then(|| Reading {
            id: best.id,
            corners_px: std::array::from_fn(|i| outline[(i + best.k) % 4]),
            relative_rms,
            margin: Some(margin),
            blur_px: fit.blur_cells / fit.to_cells.scale(),
            hint: Hint {
                domain: samples.domain,
                blur_px: fit.blur_cells / fit.to_cells.scale(),
                levels: best.levels,
                ranked_relative_rms: relative_rms,
            },
        })
    }

    /// Every code in every rotation fitted to `stats`; the best and the runner-up. With
    /// the nibble tables, the group count is matched once a ranking, not once a
    /// hypothesis, and each fit is inlined (a call, a jump table and the tables' bounds
    /// checks were about a third of a hypothesis's instructions).
    fn rank(&self, stats: &Stats) -> Ranking {
        match &stats.nibbles {
            Some(t) if t.groups == 4 => {
                self.rank_by(|m| stats.fit_sums(stats.table_sums::<4>(t, m)))
            }
            Some(t) if t.groups == 3 => {
                self.rank_by(|m| stats.fit_sums(stats.table_sums::<3>(t, m)))
            }
            Some(t) if t.groups == 2 => {
                self.rank_by(|m| stats.fit_sums(stats.table_sums::<2>(t, m)))
            }
            Some(t) if t.groups == 1 => {
                self.rank_by(|m| stats.fit_sums(stats.table_sums::<1>(t, m)))
            }
            _ => self.rank_by(|m| stats.fit(m)),
        }
    }

    #[inline(always)]
    fn rank_by(&self, fit: impl Fn(u64) -> Option<(f64, [f64; 2])>) -> Ranking {
        let mut rank = Ranking::default();
        for (id, masks) in self.rotated.iter().enumerate() {
            for (k, &mask) in masks.iter().enumerate() {
                if let Some((rss, levels)) = fit(mask) {
                    rank.offer(Hypothesis {
                        rss,
                        id: id as u32,
                        k,
                        mask,
                        levels,
                    });
                }
            }
        }
        rank
    }
}

/// A hypothesis's contrast (grey levels) and RMS residual over it; `None` if it has none.
fn relative_fit(samples: &Samples, h: &Hypothesis) -> Option<(f64, f64)> {
    let [black, white] = [h.levels[0], h.levels[0] + h.levels[1]];
    let contrast = samples.domain.to_code(white) - samples.domain.to_code(black);
    let count = samples.values.len() as f64;
    (h.rss.is_finite() && contrast > 0.0).then(|| (contrast, (h.rss / count).sqrt() / contrast))
}

/// One code in one rotation, fitted: residual, and `[black, white - black]` (linear).
#[derive(Debug, Clone, Copy)]
struct Hypothesis {
    rss: f64,
    id: u32,
    k: usize,
    mask: u64,
    levels: [f64; 2],
}

/// The best hypothesis and the runner-up's residual.
#[derive(Debug, Clone, Copy)]
struct Ranking {
    best: Hypothesis,
    second: f64,
}

impl Default for Ranking {
    fn default() -> Ranking {
        Ranking {
            best: Hypothesis {
                rss: f64::INFINITY,
                id: 0,
                k: 0,
                mask: 0,
                levels: [0.0; 2],
            },
            second: f64::INFINITY,
        }
    }
}

impl Ranking {
    fn offer(&mut self, h: Hypothesis) {
        if h.rss < self.best.rss {
            self.second = self.best.rss;
            self.best = h;
        } else if h.rss < self.second {
            self.second = h.rss;
        }
    }
}

/// Columns of the ranking regression: `W0`, then one per data cell.
const MAX_COLS: usize = 1 + 49;

/// The weighted least-squares sums of one candidate at one outline and blur, with the
/// black level and the outside (`1`, `O`) projected out.
struct Stats {
    bits: usize,
    /// Raw sums: `Z^T Z` (`Z = [1, O]`), `Z^T X`, `Z^T y`, `X^T X`, `X^T y`, `y^T y`.
    zz: [[f64; 2]; 2],
    zx: [Vec<f64>; 2],
    zy: [f64; 2],
    xx: Vec<f64>,
    xy: Vec<f64>,
    yy: f64,
    /// Projected (`P = I - Z (Z^T Z)^-1 Z^T`): `X^T P X`, `X^T P y`, `y^T P y`.
    pxx: Vec<f64>,
    pxy: Vec<f64>,
    pyy: f64,
    /// `(Z^T Z)^-1 Z^T X` and `(Z^T Z)^-1 Z^T y`, for the levels.
    bx: [Vec<f64>; 2],
    by: [f64; 2],
    x: Vec<f64>,
    /// The projected sums over the data cells grouped four bits at a time, for
    /// [`Stats::fit`] in a few table lookups (codes of at most [`NIBBLE_BITS`] bits).
    nibbles: Option<Nibbles>,
}

/// One sum's column terms (`Z^T X`, `X^T y` and `X^T X`, over its `cols` columns), where
/// [`Stats::add`] and [`Stats::add_both`] put a pixel's products.
struct Columns<'a> {
    cols: usize,
    zx: [&'a mut [f64]; 2],
    xy: &'a mut [f64],
    xx: &'a mut [f64],
}

impl<'a> Columns<'a> {
    fn of(stats: &'a mut Stats, cols: usize) -> Self {
        let [zx0, zx1] = &mut stats.zx;
        Self {
            cols,
            zx: [&mut zx0[..cols], &mut zx1[..cols]],
            xy: &mut stats.xy[..cols],
            xx: &mut stats.xx[..cols * cols],
        }
    }

    /// Column `i`'s products with weight `wx` (the pixel's weight times `x[i]`): its
    /// `Z^T X` (with the outside `o`) and `X^T y` (value `y`) entries, and row `i` of
    /// `X^T X` over the columns `from..` of the row that `tail` holds (`x[from..hi]`),
    /// plus `W0`'s own product `x[0]` when `i` is 0. A zero `wx` adds nothing.
    #[inline(always)]
    fn add(&mut self, x: &[f64], i: usize, (from, tail): (usize, &[f64]), wx: f64, o: f64, y: f64) {
        if wx == 0.0 {
            return;
        }
        let cols = self.cols;
        self.zx[0][i] += wx;
        self.zx[1][i] += wx * o;
        self.xy[i] += wx * y;
        let row = &mut self.xx[i * cols..(i + 1) * cols];
        if i == 0 {
            row[0] += wx * x[0];
        }
        // Slices of one length: the loop runs two columns an instruction.
        for (g, xj) in row[from..from + tail.len()].iter_mut().zip(tail) {
            *g += wx * xj;
        }
    }
}

/// Codes of at most this many bits are ranked by [`Nibbles`].
const NIBBLE_BITS: usize = 16;
const NIBBLES: usize = NIBBLE_BITS / 4;
/// Pairs of groups `g <= h`.
const PAIRS: usize = NIBBLES * (NIBBLES + 1) / 2;

/// For each group `g` of four data bits and each value `v` of those bits, the sums of
/// [`Stats`]'s projected terms over the set bits: with `W = X b`, `b = [1, bits]`,
/// `b^T P b`, `X^T P y . b` and `bx[0] . b` are sums of a few entries.
struct Nibbles {
    groups: usize,
    /// `sum_{i in v} pxx[0][i]`, `sum_{i in v} pxy[i]`, `sum_{i in v} bx[0][i]`.
    w0: [[f64; 16]; NIBBLES],
    xy: [[f64; 16]; NIBBLES],
    bx: [[f64; 16]; NIBBLES],
    /// `pair[g][h][v][u] = sum_{i in (g, v), j in (h, u)} pxx[i][j]`, `g <= h`.
    pair: Box<[[[f64; 16]; 16]; PAIRS]>,
    /// `rows[i][h][u] = sum_{j in (h, u)} pxx[i][j]`, to build `pair`.
    rows: Vec<[[f64; 16]; NIBBLES]>,
}

impl Nibbles {
    /// The pairs `g <= h`, row by row: `(0, 0), (0, 1), .., (1, 1), ..`.
    #[inline(always)]
    fn pair_index(g: usize, h: usize) -> usize {
        const AT: [[usize; NIBBLES]; NIBBLES] = {
            let mut at = [[0; NIBBLES]; NIBBLES];
            let mut k = 0;
            let mut g = 0;
            while g < NIBBLES {
                let mut h = g;
                while h < NIBBLES {
                    at[g][h] = k;
                    k += 1;
                    h += 1;
                }
                g += 1;
            }
            at
        };
        AT[g][h]
    }

    /// Zeroed tables, element by element: `vec![table; n]` of these arrays checked every
    /// entry for zero and then copied them (about 50 000 instructions a `Stats`, 2.5 % of
    /// a first frame's).
    fn new(bits: usize) -> Nibbles {
        Nibbles {
            groups: bits.div_ceil(4),
            w0: [[0.0; 16]; NIBBLES],
            xy: [[0.0; 16]; NIBBLES],
            bx: [[0.0; 16]; NIBBLES],
            pair: (0..PAIRS)
                .map(|_| [[0.0; 16]; 16])
                .collect::<Box<[_]>>()
                .try_into()
                .expect("PAIRS tables"),
            rows: (0..1 + bits).map(|_| [[0.0; 16]; NIBBLES]).collect(),
        }
    }

    /// The tables of the projected sums of a code of `bits` bits.
    #[expect(
        clippy::needless_range_loop,
        reason = "groups g <= h index a pair table"
    )]
    fn fill(&mut self, bits: usize, pxx: &[f64], pxy: &[f64], bx0: &[f64]) {
        let cols = 1 + bits;
        let groups = self.groups;
        // Column of bit `t` of group `g`, if the code has it.
        let col = |g: usize, t: usize| (4 * g + t < bits).then_some(1 + 4 * g + t);
        // Each table over a slice of its own (a closure a table was a call an entry).
        let sums = |f: &[f64]| {
            let mut out = [[0.0; 16]; NIBBLES];
            for (g, row) in out.iter_mut().enumerate().take(groups) {
                for v in 1..16usize {
                    let t = v.trailing_zeros() as usize;
                    row[v] = row[v & (v - 1)] + col(g, t).map_or(0.0, |i| f[i]);
                }
            }
            out
        };
        self.w0 = sums(&pxx[..cols]);
        self.xy = sums(&pxy[..cols]);
        self.bx = sums(&bx0[..cols]);
        // Row sums first: rows[i][h][u] = sum_{j in (h, u)} pxx[i][j].
        let rows = &mut self.rows;
        for (i, r) in rows.iter_mut().enumerate().skip(1) {
            for (h, rh) in r.iter_mut().enumerate().take(groups) {
                for u in 1..16usize {
                    let t = u.trailing_zeros() as usize;
                    rh[u] = rh[u & (u - 1)] + col(h, t).map_or(0.0, |j| pxx[i * cols + j]);
                }
            }
        }
        for g in 0..groups {
            for h in g..groups {
                let table = &mut self.pair[Nibbles::pair_index(g, h)];
                for v in 1..16usize {
                    let t = v.trailing_zeros() as usize;
                    let prev = table[v & (v - 1)];
                    match col(g, t) {
                        Some(i) => {
                            for ((t, p), r) in table[v].iter_mut().zip(&prev).zip(&rows[i][h]) {
                                *t = p + r;
                            }
                        }
                        None => table[v] = prev,
                    }
                }
            }
        }
    }

    /// `(sum_{i, j in mask} pxx[i][j] + 2 sum_{i in mask} pxx[0][i], sum_{i in mask}
    /// pxy[i], sum_{i in mask} bx[0][i])`, bit `d` of `mask` being column `1 + d`.
    fn sums(&self, mask: u64) -> (f64, f64, f64) {
        match self.groups {
            4 => self.sums_of::<4>(mask),
            3 => self.sums_of::<3>(mask),
            2 => self.sums_of::<2>(mask),
            1 => self.sums_of::<1>(mask),
            _ => (0.0, 0.0, 0.0),
        }
    }

    /// [`Nibbles::sums`] for `G` groups, a constant: the loops unrolled, the tables' indices
    /// known in range (a third of the instructions of a ranking's fits).
    #[inline(always)]
    fn sums_of<const G: usize>(&self, mask: u64) -> (f64, f64, f64) {
        let v: [usize; G] = std::array::from_fn(|g| (mask >> (4 * g) & 15) as usize);
        let (mut sxx, mut sxy, mut bw) = (0.0, 0.0, 0.0);
        for g in 0..G {
            sxx += 2.0 * self.w0[g][v[g]];
            sxy += self.xy[g][v[g]];
            bw += self.bx[g][v[g]];
            sxx += self.pair[Nibbles::pair_index(g, g)][v[g]][v[g]];
            for h in g + 1..G {
                sxx += 2.0 * self.pair[Nibbles::pair_index(g, h)][v[g]][v[h]];
            }
        }
        (sxx, sxy, bw)
    }
}

impl Stats {
    fn new(bits: usize) -> Stats {
        let cols = 1 + bits;
        assert!(cols <= MAX_COLS);
        Stats {
            bits,
            zz: [[0.0; 2]; 2],
            zx: [vec![0.0; cols], vec![0.0; cols]],
            zy: [0.0; 2],
            xx: vec![0.0; cols * cols],
            xy: vec![0.0; cols],
            yy: 0.0,
            pxx: vec![0.0; cols * cols],
            pxy: vec![0.0; cols],
            pyy: 0.0,
            bx: [vec![0.0; cols], vec![0.0; cols]],
            by: [0.0; 2],
            x: vec![0.0; cols],
            nibbles: (bits <= NIBBLE_BITS).then(|| Nibbles::new(bits)),
        }
    }

    /// The sums over `samples` for the outline `to_cells` and a blur of `s` cells.
    fn accumulate(&mut self, samples: &Samples, to_cells: &Affine, n: usize, s: f64) {
        self.reset();
        let cells = n + 2;
        let mut x = std::mem::take(&mut self.x);
        let mut axes = [[0.0; MAX_BOUNDS]; 2];
        for (y, w, p) in samples.iter() {
            let (o, span) = design_row(&mut x, &mut axes, to_cells.apply(p), s, n, cells);
            self.add(&x, span, o, y, w);
        }
        self.x = x;
        self.finish();
    }

    /// [`Stats::accumulate`] of two copies of one set of pixels (`a` into `self`, `b`
    /// into `other`: the same pixels in two domains), the model's terms computed once a
    /// pixel for both. The same sums as two calls, in half the blurred-cell evaluations.
    fn accumulate_both(
        &mut self,
        other: &mut Stats,
        a: &Samples,
        b: &Samples,
        to_cells: &Affine,
        n: usize,
        s: f64,
    ) {
        debug_assert_eq!(a.at_px, b.at_px);
        self.reset();
        other.reset();
        let cells = n + 2;
        let mut x = std::mem::take(&mut self.x);
        let mut axes = [[0.0; MAX_BOUNDS]; 2];
        for (i, p) in a.at_px.iter().enumerate() {
            let (o, span) = design_row(&mut x, &mut axes, to_cells.apply(*p), s, n, cells);
            Stats::add_both(
                [&mut *self, &mut *other],
                &x,
                span,
                o,
                [a.values[i], b.values[i]],
                [a.weights[i], b.weights[i]],
            );
        }
        self.x = x;
        self.finish();
        other.finish();
    }

    fn reset(&mut self) {
        self.zz = [[0.0; 2]; 2];
        self.zy = [0.0; 2];
        self.yy = 0.0;
        let [z0, z1] = &mut self.zx;
        for v in [z0, z1, &mut self.xx, &mut self.xy] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
    }

    /// One pixel's terms: the model's row `x` (`W0`, then the data cells, 0 outside the
    /// columns `span`), the outside `o`, the value `y` and weight `w`. Only the products
    /// of `W0` and the span's columns are added: the others are 0 and leave every sum as
    /// it is (a sum starts at +0, and adding a zero of either sign to it, or to anything
    /// else, changes nothing). Most of a pixel's data cells are beyond the blur's reach.
    #[inline]
    fn add(&mut self, x: &[f64], span: (usize, usize), o: f64, y: f64, w: f64) {
        let cols = 1 + self.bits;
        self.add_z(o, y, w);
        let x = &x[..cols];
        let span = (span.0.clamp(1, cols), span.1.clamp(1, cols));
        let mut sums = Columns::of(self, cols);
        for i in std::iter::once(0).chain(span.0..span.1) {
            let from = i.max(span.0);
            sums.add(x, i, (from, &x[from..span.1]), w * x[i], o, y);
        }
    }

    /// A pixel's terms of `Z^T Z`, `Z^T y` and `y^T y` (outside `o`, value `y`, weight `w`).
    #[inline(always)]
    fn add_z(&mut self, o: f64, y: f64, w: f64) {
        self.zz[0][0] += w;
        self.zz[0][1] += w * o;
        self.zz[1][1] += w * o * o;
        self.zy[0] += w * y;
        self.zy[1] += w * o * y;
        self.yy += w * y * y;
    }

    /// [`Stats::add`] of one row `x` to two sums (`stats`, with their values `y` and
    /// weights `w`): the same sums, the row's columns walked once for both.
    #[inline]
    fn add_both(
        stats: [&mut Stats; 2],
        x: &[f64],
        span: (usize, usize),
        o: f64,
        y: [f64; 2],
        w: [f64; 2],
    ) {
        let [a, b] = stats;
        let cols = 1 + a.bits;
        assert_eq!(cols, 1 + b.bits);
        a.add_z(o, y[0], w[0]);
        b.add_z(o, y[1], w[1]);
        let x = &x[..cols];
        let span = (span.0.clamp(1, cols), span.1.clamp(1, cols));
        let (mut a, mut b) = (Columns::of(a, cols), Columns::of(b, cols));
        for i in std::iter::once(0).chain(span.0..span.1) {
            let from = i.max(span.0);
            let tail = (from, &x[from..span.1]);
            a.add(x, i, tail, w[0] * x[i], o, y[0]);
            b.add(x, i, tail, w[1] * x[i], o, y[1]);
        }
    }

    /// The projections and tables from the raw sums.
    fn finish(&mut self) {
        let cols = 1 + self.bits;
        self.zz[1][0] = self.zz[0][1];
        let det = self.zz[0][0] * self.zz[1][1] - self.zz[0][1] * self.zz[1][0];
        let inv = if det.abs() > 1e-12 * self.zz[0][0].powi(2) {
            [
                [self.zz[1][1] / det, -self.zz[0][1] / det],
                [-self.zz[1][0] / det, self.zz[0][0] / det],
            ]
        } else {
            // No outside in view: project out the constant alone.
            [[1.0 / self.zz[0][0], 0.0], [0.0, 0.0]]
        };
        let solve = |v: [f64; 2]| {
            [
                inv[0][0] * v[0] + inv[0][1] * v[1],
                inv[1][0] * v[0] + inv[1][1] * v[1],
            ]
        };
        self.by = solve(self.zy);
        for i in 0..cols {
            let b = solve([self.zx[0][i], self.zx[1][i]]);
            self.bx[0][i] = b[0];
            self.bx[1][i] = b[1];
        }
        self.pyy = self.yy - (self.by[0] * self.zy[0] + self.by[1] * self.zy[1]);
        for i in 0..cols {
            self.pxy[i] = self.xy[i] - (self.bx[0][i] * self.zy[0] + self.bx[1][i] * self.zy[1]);
            for j in i..cols {
                let p = self.xx[i * cols + j]
                    - (self.bx[0][i] * self.zx[0][j] + self.bx[1][i] * self.zx[1][j]);
                self.pxx[i * cols + j] = p;
                self.pxx[j * cols + i] = p;
            }
        }
        if let Some(t) = &mut self.nibbles {
            t.fill(self.bits, &self.pxx, &self.pxy, &self.bx[0]);
        }
    }

    /// Weighted residual sum of squares (grey levels squared) and `[black, white -
    /// black]` (linear light) of the best `a + c W + e O` with the white data cells
    /// `mask`; `None` for a fit whose white is darker than its black.
    fn fit(&self, mask: u64) -> Option<(f64, [f64; 2])> {
        // W = X b with b = [1, bits of mask].
        let sums = match &self.nibbles {
            Some(t) => {
                let (xx, xy, bw) = t.sums(mask);
                (self.pxx[0] + xx, self.pxy[0] + xy, self.bx[0][0] + bw)
            }
            None => self.sums_bit_by_bit(mask),
        };
        self.fit_sums(sums)
    }

    /// [`Stats::fit`]'s sums from the nibble tables `t` of `G` groups.
    #[inline(always)]
    fn table_sums<const G: usize>(&self, t: &Nibbles, mask: u64) -> (f64, f64, f64) {
        let (xx, xy, bw) = t.sums_of::<G>(mask);
        (self.pxx[0] + xx, self.pxy[0] + xy, self.bx[0][0] + bw)
    }

    /// [`Stats::fit`] from its sums `b^T P_xx b`, `P_xy . b` and `bx[0] . b`.
    #[inline(always)]
    fn fit_sums(&self, (sxx, sxy, bw): (f64, f64, f64)) -> Option<(f64, [f64; 2])> {
        if sxx <= 1e-12 || sxy <= 0.0 {
            return None;
        }
        let c = sxy / sxx;
        let rss = (self.pyy - sxy * sxy / sxx).max(0.0);
        // The black level: a = by[0] - c (bx[0] . b).
        Some((rss, [self.by[0] - c * bw, c]))
    }

    /// `b^T P_xx b`, `P_xy . b` and `bx[0] . b` for `b = [1, bits of mask]`, bit by bit.
    fn sums_bit_by_bit(&self, mask: u64) -> (f64, f64, f64) {
        let cols = 1 + self.bits;
        let (mut sxx, mut sxy) = (self.pxx[0], self.pxy[0]);
        let mut m = mask;
        while m != 0 {
            let i = 1 + m.trailing_zeros() as usize;
            m &= m - 1;
            sxy += self.pxy[i];
            sxx += 2.0 * self.pxx[i];
            let row = &self.pxx[i * cols..(i + 1) * cols];
            let mut rest = mask;
            while rest != 0 {
                let j = 1 + rest.trailing_zeros() as usize;
                rest &= rest - 1;
                sxx += row[j];
            }
        }
        let mut bw = self.bx[0][0];
        let mut m = mask;
        while m != 0 {
            let i = 1 + m.trailing_zeros() as usize;
            m &= m - 1;
            bw += self.bx[0][i];
        }
        (sxx, sxy, bw)
    }
}

/// The ranking regression's row of the pixel at cell coordinates `q` for a blur of `s`
/// cells, into `x` (`W0`: the quiet zone ring, then one column per data cell), its outside
/// `O` and the columns `lo..hi` of the data cells that may be nonzero (every other data
/// cell is beyond the blur's reach: 0); `axes` is room for the two axes' CDFs, kept from
/// pixel to pixel.
#[inline]
fn design_row(
    x: &mut [f64],
    axes: &mut [[f64; MAX_BOUNDS]; 2],
    q: [f64; 2],
    s: f64,
    n: usize,
    cells: usize,
) -> (f64, (usize, usize)) {
    let [ax, ay] = axes;
    let reach_x = Axis::cdf_into(ax, q[0], s, cells);
    let reach_y = Axis::cdf_into(ay, q[1], s, cells);
    // Boundary b is at index b + 1.
    let t = cells;
    let (qx, qy) = (ax[t + 2] - ax[0], ay[t + 2] - ay[0]);
    let (mx, my) = (ax[t + 1] - ax[1], ay[t + 1] - ay[1]);
    x[0] = qx * qy - mx * my;
    let mut dx = [0.0; MAX_CELLS];
    for (c, d) in dx.iter_mut().enumerate().take(n) {
        *d = ax[c + 3] - ax[c + 2];
    }
    for (r, row) in x[1..1 + n * n].chunks_exact_mut(n).enumerate() {
        let dy = ay[r + 3] - ay[r + 2];
        for (v, d) in row.iter_mut().zip(&dx) {
            *v = dy * d;
        }
    }
    // Data cell c lies between boundary indices c + 2 and c + 3: 0 unless the upper is
    // from `first` on and the lower below `end`.
    let cells_of = |(first, end): (usize, usize)| {
        (first.saturating_sub(3).min(n), end.saturating_sub(2).min(n))
    };
    let ((c0, c1), (r0, r1)) = (cells_of(reach_x), cells_of(reach_y));
    let span = if c0 < c1 && r0 < r1 {
        (1 + r0 * n + c0, 1 + (r1 - 1) * n + c1)
    } else {
        (1, 1)
    };
    (1.0 - qx * qy, span)
}

/// Data cell `(r, c)` of a marker read with corner `k` as its top-left -> the cell of
/// the outline's grid (corner 0 at the top-left).
fn rotate(n: usize, k: usize, r: usize, c: usize) -> (usize, usize) {
    match k {
        0 => (r, c),
        1 => (c, n - 1 - r),
        2 => (n - 1 - r, n - 1 - c),
        _ => (n - 1 - c, r),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nibble_tables_sum_as_bit_by_bit() {
        // A 4 x 4 marker's sums over a noisy 40 x 40 image: every one of the 2^16 masks
        // gives the same sums both ways (to rounding).
        let (w, h) = (40usize, 40usize);
        let mut state = 12_345u32;
        let data: Vec<u8> = (0..w * h)
            .map(|i| {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                let (x, y) = (i % w, i / w);
                let base: u32 = if (x / 3 + y / 4) % 2 == 0 { 40 } else { 200 };
                (base + (state >> 16) % 30) as u8
            })
            .collect();
        let img = GrayView {
            data: &data,
            width: w,
            height: h,
            step: w,
        };
        let corners = [[12.3, 11.8], [25.1, 12.6], [24.4, 25.2], [11.7, 24.5]];
        let to_cells = Affine::from_corners(&corners, 6.0).unwrap();
        let samples = Samples::gather(&img, &to_cells, 6.0, SAMPLE_MARGIN_CELLS).unwrap();
        let mut stats = Stats::new(16);
        // The tables are refilled in place: a first accumulation leaves nothing behind.
        stats.accumulate(&samples, &to_cells, 4, 0.9);
        stats.accumulate(&samples, &to_cells, 4, 0.4);
        let tables = stats.nibbles.as_ref().unwrap();
        for mask in 0..1u64 << 16 {
            let (xx, xy, bw) = tables.sums(mask);
            let (a, b, c) = (stats.pxx[0] + xx, stats.pxy[0] + xy, stats.bx[0][0] + bw);
            let (ea, eb, ec) = stats.sums_bit_by_bit(mask);
            let close = |p: f64, q: f64| (p - q).abs() <= 1e-9 * (1.0 + q.abs());
            assert!(
                close(a, ea) && close(b, eb) && close(c, ec),
                "{mask:#x}: {a} {b} {c} against {ea} {eb} {ec}"
            );
        }
    }
}
