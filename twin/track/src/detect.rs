//! ArUco detection with OpenCV (contrib `aruco`, OpenCV 4.6): ids and rough corners.
//!
//! One pass per marker family: when the robot and reference dictionaries are of the same
//! family (DICT_4X4_50 and DICT_4X4_100), one pass with the larger finds both, since the
//! smaller is its prefix and both correct one bit error. The detector is tuned for small
//! markers (12 px): one adaptive-threshold window, small minimum perimeter, no corner
//! refinement (the crate's own edge fit does that, see `refine`). That is the search of a
//! band of rows or a mosaic of windows (a tracked frame); a full search of a frame
//! ([`Detector::outlines`]) runs OpenCV's candidate search without its reading of the bits,
//! on a local mean shared by the dark and the bright outlines, and leaves every outline to
//! the crate's readings.

use opencv::aruco::{self, DetectorParameters, PREDEFINED_DICTIONARY_NAME as Name};
use opencv::core::{self, Mat, Point2f, Ptr, Rect, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use crate::config::{Dictionary, TrackerConfig};
use crate::decode::Codes;
use crate::error::{Result, TrackError};
use crate::threshold::{Plane, dark_and_bright, drop_specks};

/// A detected marker: id and corners in pixels, OpenCV order (the marker image's top-left,
/// top-right, bottom-right, bottom-left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawMarker {
    pub id: u32,
    pub corners_px: [[f64; 2]; 4],
}

/// What one frame's detection found: OpenCV's markers and, per pass, the outlines it
/// rejected (for `decode` to read again).
#[derive(Debug, Default)]
pub struct Detections {
    /// `(pass, marker)`: OpenCV's readings.
    pub accepted: Vec<(usize, RawMarker)>,
    /// `(pass, corners)`: outlines in OpenCV's clockwise order, any starting corner.
    pub rejected: Vec<(usize, [[f64; 2]; 4])>,
}

pub struct Detector {
    passes: Vec<Ptr<aruco::Dictionary>>,
    codes: Vec<Codes>,
    params: Ptr<DetectorParameters>,
    window_px: i32,
    threshold_constant: f64,
    smoothing_px: f64,
}

/// The detector's parameters, tuned for small markers, with the perimeter limits (rates of
/// the searched image's larger side) times `perimeter_scale`: an image smaller than the
/// frame (a mosaic of windows) is searched for markers of the frame's sizes.
fn tuned_params(
    window_px: i32,
    constant: f64,
    perimeter_scale: f64,
) -> Result<Ptr<DetectorParameters>> {
    let mut params = DetectorParameters::create()?;
    params.set_adaptive_thresh_win_size_min(window_px);
    params.set_adaptive_thresh_win_size_max(window_px);
    params.set_adaptive_thresh_win_size_step(10);
    params.set_adaptive_thresh_constant(constant);
    // Perimeter limits as fractions of the image's larger side: 0.015 of 1280 px is
    // a 5 px marker, 0.5 a 160 px one.
    params.set_min_marker_perimeter_rate(0.015 * perimeter_scale);
    params.set_max_marker_perimeter_rate(0.5 * perimeter_scale);
    params.set_polygonal_approx_accuracy_rate(0.05);
    params.set_min_distance_to_border(2);
    // Read the bits from the middle fifth of each cell only: the contour's corners
    // are half a pixel off and a cell is 2 px.
    params.set_perspective_remove_ignored_margin_per_cell(0.4);
    params.set_corner_refinement_method(aruco::CornerRefineMethod::CORNER_REFINE_NONE as i32);
    Ok(params)
}

fn predefined(d: Dictionary) -> Result<Name> {
    use Name::*;
    let name = match (d.side_bits(), d.len()) {
        (4, 50) => DICT_4X4_50,
        (4, 100) => DICT_4X4_100,
        (4, 250) => DICT_4X4_250,
        (4, 1000) => DICT_4X4_1000,
        (5, 50) => DICT_5X5_50,
        (5, 100) => DICT_5X5_100,
        (5, 250) => DICT_5X5_250,
        (5, 1000) => DICT_5X5_1000,
        (6, 50) => DICT_6X6_50,
        (6, 100) => DICT_6X6_100,
        (6, 250) => DICT_6X6_250,
        (6, 1000) => DICT_6X6_1000,
        (7, 50) => DICT_7X7_50,
        (7, 100) => DICT_7X7_100,
        (7, 250) => DICT_7X7_250,
        (7, 1000) => DICT_7X7_1000,
        _ => {
            return Err(TrackError::Config {
                field: "dictionary",
                reason: format!("{d} is not an OpenCV dictionary"),
            });
        }
    };
    Ok(name)
}

impl Detector {
    pub fn new(config: &TrackerConfig) -> Result<Detector> {
        let dicts = match config.robot_dictionary.union(config.reference_dictionary) {
            Some(d) => vec![d],
            None => vec![config.robot_dictionary, config.reference_dictionary],
        };
        let passes = dicts
            .into_iter()
            .map(|d| Ok(aruco::get_predefined_dictionary(predefined(d)?)?))
            .collect::<Result<Vec<_>>>()?;
        let codes = passes.iter().map(Codes::of).collect::<Result<Vec<_>>>()?;
        let window = config.threshold_window_px as i32;
        let params = tuned_params(window, config.threshold_constant, 1.0)?;
        Ok(Detector {
            passes,
            codes,
            params,
            window_px: window,
            threshold_constant: config.threshold_constant,
            smoothing_px: config.smoothing_px,
        })
    }

    /// The pass that reads a reference marker (`reference`) or a robot's.
    pub fn pass_of(&self, reference: bool) -> usize {
        usize::from(reference && self.passes.len() > 1)
    }

    /// The codes of pass `pass`'s dictionary.
    pub fn codes(&self, pass: usize) -> &Codes {
        &self.codes[pass]
    }

    /// Markers inside `windows` only (pixels, inside the image): the windows are copied
    /// into one small mosaic with white gaps, searched in one pass per dictionary, and the
    /// corners moved back. About a twentieth of the pixels of a 1280 x 720 frame for 24
    /// markers. `bright`: the mosaic of the windows' negatives (still with white gaps) is
    /// searched instead, for the quiet zones (what it reads is returned as rejected, as
    /// [`Detector::outlines`] returns a frame's bright outlines). `noisy`: whether
    /// the frame is (from a search of real rows: the mosaic's white gaps hide the noise
    /// from [`noise_level`]), which decides the smoothing.
    pub fn detect_near(
        &self,
        gray: &Mat,
        windows: &[Rect],
        bright: bool,
        noisy: bool,
    ) -> Result<Detections> {
        const GAP_PX: i32 = 6;
        let cell = windows
            .iter()
            .map(|w| w.width.max(w.height))
            .max()
            .unwrap_or(0)
            + 2 * GAP_PX;
        let cols = (windows.len() as f64).sqrt().ceil().max(1.0) as i32;
        let rows = (windows.len() as i32 + cols - 1) / cols;
        let mut mosaic = Mat::new_rows_cols_with_default(
            rows * cell,
            cols * cell,
            core::CV_8UC1,
            Scalar::all(255.0),
        )?;
        let mut origins = Vec::with_capacity(windows.len());
        for (i, w) in windows.iter().enumerate() {
            let at = Rect::new(
                (i as i32 % cols) * cell + GAP_PX,
                (i as i32 / cols) * cell + GAP_PX,
                w.width,
                w.height,
            );
            let src = Mat::roi(gray, *w)?;
            let mut dst = Mat::roi_mut(&mut mosaic, at)?;
            if bright {
                core::bitwise_not(&src, &mut dst, &core::no_array())?;
            } else {
                src.copy_to(&mut dst)?;
            }
            origins.push((at, *w));
        }
        let smoothed = self.smoothed(&mosaic, noisy)?;
        let mut found = self.detect_in(smoothed.as_ref().unwrap_or(&mosaic), frame_side(gray))?;
        if bright {
            let read = found
                .accepted
                .drain(..)
                .map(|(pass, m)| (pass, m.corners_px));
            let read: Vec<_> = read.collect();
            found.rejected.extend(read);
        }
        let back = |q: &mut [[f64; 2]; 4]| {
            let c = [
                0.25 * q.iter().map(|p| p[0]).sum::<f64>(),
                0.25 * q.iter().map(|p| p[1]).sum::<f64>(),
            ];
            let (at, w) = origins.iter().find(|(at, _)| {
                c[0] >= f64::from(at.x)
                    && c[0] < f64::from(at.x + at.width)
                    && c[1] >= f64::from(at.y)
                    && c[1] < f64::from(at.y + at.height)
            })?;
            for p in q.iter_mut() {
                p[0] += f64::from(w.x - at.x);
                p[1] += f64::from(w.y - at.y);
            }
            Some(())
        };
        found
            .accepted
            .retain_mut(|(_, m)| back(&mut m.corners_px).is_some());
        found.rejected.retain_mut(|(_, q)| back(q).is_some());
        Ok(found)
    }

    /// The markers and outlines in the rows `band` of `gray` (the rolling search's band
    /// of this frame): OpenCV's search of the band (smoothed when noisy) and of its negative
    /// (those outlines after the band's own, as rejected: OpenCV's readings of the negative
    /// mean nothing); corners in the frame's pixels. Also whether the band is noisy (see
    /// [`noise_level`]).
    pub fn detect_band(&self, gray: &Mat, band: Rect) -> Result<(Detections, bool)> {
        // A copy, continuous for the noise estimate; a seventh of the frame by default.
        let rows = Mat::roi(gray, band)?.try_clone()?;
        let noisy = self.is_noisy(&rows)?;
        let smoothed = self.smoothed(&rows, noisy)?;
        let image = smoothed.as_ref().unwrap_or(&rows);
        let mut found = self.detect_in(image, frame_side(gray))?;
        let mut negative = Mat::default();
        core::bitwise_not(image, &mut negative, &core::no_array())?;
        let bright = self.detect_in(&negative, frame_side(gray))?;
        found.rejected.extend(
            bright
                .accepted
                .into_iter()
                .map(|(pass, m)| (pass, m.corners_px))
                .chain(bright.rejected),
        );
        let shift = |q: &mut [[f64; 2]; 4]| {
            for p in q.iter_mut() {
                p[0] += f64::from(band.x);
                p[1] += f64::from(band.y);
            }
        };
        found
            .accepted
            .iter_mut()
            .for_each(|(_, m)| shift(&mut m.corners_px));
        found.rejected.iter_mut().for_each(|(_, q)| shift(q));
        Ok((found, noisy))
    }

    /// The full search's two binaries of `searched` (the frame smoothed as it should be,
    /// [`Detector::smoothed`]): `(dark, bright)`, 255 where a pixel is darker than its local
    /// mean by the threshold constant or more (OpenCV's inverted adaptive threshold, one
    /// window: `src - mean <= -floor(constant)`), or brighter by as much (the threshold of
    /// the negative image), 0 elsewhere; one pass for both (`threshold`), exactly OpenCV's
    /// (`the_thresholds_are_opencvs_adaptive_threshold`).
    pub fn thresholds(&self, searched: &Mat) -> Result<(Mat, Mat)> {
        let (rows, cols) = (searched.rows(), searched.cols());
        let step = searched.mat_step().first().copied().unwrap_or(0);
        let plane = Plane {
            data: searched.data_bytes()?,
            width: cols as usize,
            height: rows as usize,
            step,
        };
        let least = self.threshold_constant.floor().clamp(0.0, 255.0) as u8;
        // SAFETY: an 8-bit Mat of this size whose every byte `dark_and_bright` writes
        // before anything reads it (zeroing two frames first was 2 % of a first frame).
        let blank = || unsafe { Mat::new_rows_cols(rows, cols, core::CV_8UC1) };
        let (mut dark, mut bright) = (blank()?, blank()?);
        dark_and_bright(
            &plane,
            self.window_px as usize,
            least,
            dark.data_bytes_mut()?,
            bright.data_bytes_mut()?,
        );
        Ok((dark, bright))
    }

    /// The full search's outlines of a frame from one of its binaries (`binary`, from
    /// [`Detector::thresholds`]: the dark pixels, or the bright ones: a marker's white quiet
    /// zone; under blur a small marker's thin black border rarely closes into an outline,
    /// while its white margin still does): OpenCV's candidate search without its reading of
    /// the bits, the binary traced as contours and kept as OpenCV keeps a candidate: a
    /// perimeter within the limits, four corners after the polygon fit, convex, corners
    /// apart, off the image's border, in clockwise order, the larger of two outlines at one
    /// place. Every outline is returned as rejected, for each pass: the readings
    /// (`candidates`) read the quick way what is sharp and by the model what is not, so
    /// OpenCV's reading of the bits (a fifth of its search, and it reads none of the
    /// independent frames' blurred markers) is not run, nor its adaptive threshold.
    ///
    /// `binary` is cleared of its specks first (`threshold::drop_specks`: components within
    /// a 3 x 3 block, whose contours are shorter than the least perimeter of a frame of
    /// 1134 px or more), which changes no outline kept and more than halves `findContours`'s
    /// time on a noisy frame.
    pub fn outlines(&self, binary: &mut Mat) -> Result<Detections> {
        let (cols, rows) = (binary.cols(), binary.rows());
        let least = (OUTLINE_MIN_PERIMETER_RATE * f64::from(cols.max(rows))) as usize;
        if least > SPECK_CONTOUR_MAX_POINTS && binary.is_continuous() {
            drop_specks(binary.data_bytes_mut()?, cols as usize, rows as usize);
        }
        self.outlines_of(binary)
    }

    /// [`Detector::outlines`] of `binary` as it is.
    fn outlines_of(&self, binary: &Mat) -> Result<Detections> {
        let mut contours = Vector::<Vector<core::Point>>::new();
        imgproc::find_contours(
            &binary,
            &mut contours,
            imgproc::RETR_LIST,
            imgproc::CHAIN_APPROX_NONE,
            core::Point::new(0, 0),
        )?;
        let (cols, rows) = (binary.cols(), binary.rows());
        let side = f64::from(cols.max(rows));
        let (min_perimeter, max_perimeter) = (
            (OUTLINE_MIN_PERIMETER_RATE * side) as usize,
            (OUTLINE_MAX_PERIMETER_RATE * side) as usize,
        );
        // (outline, contour length, area)
        let mut kept: Vec<([[f64; 2]; 4], usize, f64)> = Vec::new();
        let mut approx = Vector::<core::Point>::new();
        for contour in contours.iter() {
            let len = contour.len();
            if len < min_perimeter || len > max_perimeter {
                continue;
            }
            imgproc::approx_poly_dp(
                &contour,
                &mut approx,
                len as f64 * OUTLINE_APPROX_RATE,
                true,
            )?;
            if approx.len() != 4 || !imgproc::is_contour_convex(&approx)? {
                continue;
            }
            let p: Vec<[f64; 2]> = approx
                .iter()
                .map(|q| [f64::from(q.x), f64::from(q.y)])
                .collect();
            let min_dist_sq = (0..4)
                .map(|j| {
                    let (a, b) = (p[j], p[(j + 1) % 4]);
                    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                })
                .fold(f64::INFINITY, f64::min);
            let min_corner = len as f64 * OUTLINE_MIN_CORNER_RATE;
            if min_dist_sq < min_corner * min_corner {
                continue;
            }
            let border = f64::from(OUTLINE_MIN_BORDER_PX);
            let near_border = p.iter().any(|q| {
                q[0] < border
                    || q[1] < border
                    || q[0] > f64::from(cols - 1) - border
                    || q[1] > f64::from(rows - 1) - border
            });
            if near_border {
                continue;
            }
            let mut q = [p[0], p[1], p[2], p[3]];
            // Clockwise in the image (y down), as OpenCV orders its candidates.
            let (d1, d2) = (sub(q[1], q[0]), sub(q[2], q[0]));
            if d1[0] * d2[1] - d1[1] * d2[0] < 0.0 {
                q.swap(1, 3);
            }
            kept.push((q, len, quad_area(&q)));
        }
        // Two outlines at one place (the inside and the outside of one thin ring): the
        // larger is kept, as OpenCV keeps it.
        let mut dropped = vec![false; kept.len()];
        for i in 0..kept.len() {
            for j in i + 1..kept.len() {
                if dropped[i] || dropped[j] {
                    continue;
                }
                let least = kept[i].1.min(kept[j].1) as f64 * OUTLINE_MIN_DISTANCE_RATE;
                let close = (0..4).any(|fc| {
                    let d: f64 = (0..4)
                        .map(|c| {
                            let (a, b) = (kept[i].0[(c + fc) % 4], kept[j].0[c]);
                            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                        })
                        .sum();
                    d / 4.0 < least * least
                });
                if close {
                    if kept[i].2 >= kept[j].2 {
                        dropped[j] = true;
                    } else {
                        dropped[i] = true;
                    }
                }
            }
        }
        let mut out = Detections::default();
        for ((q, _, _), gone) in kept.iter().zip(&dropped) {
            if !gone {
                out.rejected
                    .extend((0..self.passes.len()).map(|pass| (pass, *q)));
            }
        }
        Ok(out)
    }

    /// Whether `gray` is noisy enough to be smoothed before the outline search (see
    /// [`noise_level`]); never when `smoothing_px` is 0.
    pub fn is_noisy(&self, gray: &Mat) -> Result<bool> {
        Ok(self.smoothing_px > 0.0 && noise_level(gray)? >= NOISY_GREY_LEVELS)
    }

    /// `gray` smoothed by `smoothing_px` if `noisy` (`None`: search it as it is).
    pub fn smoothed(&self, gray: &Mat, noisy: bool) -> Result<Option<Mat>> {
        if !noisy || self.smoothing_px <= 0.0 {
            return Ok(None);
        }
        let mut s = Mat::default();
        imgproc::gaussian_blur(
            gray,
            &mut s,
            core::Size::new(0, 0),
            self.smoothing_px,
            self.smoothing_px,
            core::BORDER_REPLICATE,
        )?;
        Ok(Some(s))
    }

    /// OpenCV's search of `gray`, for markers of the sizes they have in a frame whose larger
    /// side is `frame_side_px` (`gray` may be a band or a mosaic cut from it).
    fn detect_in(&self, gray: &Mat, frame_side_px: i32) -> Result<Detections> {
        let side = gray.cols().max(gray.rows()).max(1);
        let scaled;
        let params = if side == frame_side_px {
            &self.params
        } else {
            let scale = f64::from(frame_side_px) / f64::from(side);
            scaled = tuned_params(self.window_px, self.threshold_constant, scale)?;
            &scaled
        };
        let mut out = Detections::default();
        for (pass, dict) in self.passes.iter().enumerate() {
            let mut corners = Vector::<Vector<Point2f>>::new();
            let mut ids = Vector::<i32>::new();
            let mut rejected = Vector::<Vector<Point2f>>::new();
            aruco::detect_markers(gray, dict, &mut corners, &mut ids, params, &mut rejected)?;
            for (id, quad) in ids.iter().zip(corners.iter()) {
                if let (Some(corners_px), Ok(id)) = (quad_of(&quad), u32::try_from(id)) {
                    out.accepted.push((pass, RawMarker { id, corners_px }));
                }
            }
            out.rejected.extend(
                rejected
                    .iter()
                    .filter_map(|q| quad_of(&q))
                    .map(|q| (pass, q)),
            );
        }
        Ok(out)
    }
}

/// The full search's outline limits ([`Detector::outlines`]), as [`tuned_params`] sets
/// OpenCV's for the bands and windows: perimeter (contour pixels) as rates of the frame's
/// larger side; the polygon fit's accuracy, the least side and the least distance between
/// two outlines as rates of the perimeter (OpenCV's defaults for the last two); the least
/// distance of a corner from the image's border, pixels.
const OUTLINE_MIN_PERIMETER_RATE: f64 = 0.015;
const OUTLINE_MAX_PERIMETER_RATE: f64 = 0.5;
const OUTLINE_APPROX_RATE: f64 = 0.05;
const OUTLINE_MIN_CORNER_RATE: f64 = 0.05;
const OUTLINE_MIN_DISTANCE_RATE: f64 = 0.05;
const OUTLINE_MIN_BORDER_PX: i32 = 2;
/// The most points a contour of a component within a 3 x 3 block has (`drop_specks`).
const SPECK_CONTOUR_MAX_POINTS: usize = 16;

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// The area of a simple quadrilateral (shoelace).
fn quad_area(q: &[[f64; 2]; 4]) -> f64 {
    0.5 * (0..4)
        .map(|i| {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        .abs()
}

/// Frames noisier than this (grey levels) are smoothed before the outline search.
const NOISY_GREY_LEVELS: f64 = 1.0;

/// Columns between the pixels [`noise_level`] samples: every 16th of every fourth row,
/// 14 400 of a 1280 x 720 frame (every fourth took 0.25 ms of a first frame; the median
/// of a quarter as many is as sure of 1 grey level).
const NOISE_STEP_PX: usize = 16;

/// The frame's pixel noise, grey levels: the median absolute difference between a pixel
/// and the mean of its four neighbours, on every 16th pixel of every fourth row, scaled
/// to a Gaussian's sigma (`/ 0.6745`, and `sqrt(1 + 1/4)` for the neighbours' share). Flat
/// floor dominates any frame, so edges hardly move the median.
pub fn noise_level(gray: &Mat) -> Result<f64> {
    let (w, h) = (gray.cols() as usize, gray.rows() as usize);
    let step = gray.mat_step().first().copied().unwrap_or(0);
    let data = gray.data_bytes()?;
    let mut diffs: Vec<i32> = Vec::with_capacity((w / NOISE_STEP_PX + 1) * (h / 4 + 1));
    for y in (1..h.saturating_sub(1)).step_by(4) {
        for x in (1..w.saturating_sub(1)).step_by(NOISE_STEP_PX) {
            let at = |x: usize, y: usize| i32::from(data[y * step + x]);
            let around = at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1);
            diffs.push((4 * at(x, y) - around).abs());
        }
    }
    if diffs.is_empty() {
        return Ok(0.0);
    }
    let mid = diffs.len() / 2;
    let (_, median, _) = diffs.select_nth_unstable(mid);
    Ok(f64::from(*median) / 4.0 / 0.6745 / 1.25f64.sqrt())
}

/// The larger side of a frame, pixels.
fn frame_side(gray: &Mat) -> i32 {
    gray.cols().max(gray.rows())
}

fn quad_of(quad: &Vector<Point2f>) -> Option<[[f64; 2]; 4]> {
    if quad.len() != 4 {
        return None;
    }
    let mut out = [[0.0; 2]; 4];
    for (k, p) in quad.iter().enumerate() {
        out[k] = [f64::from(p.x), f64::from(p.y)];
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropping_the_specks_keeps_every_outline() {
        // A 1280 x 720 frame of blocks (squares of 6 to 14 px, dark and bright), dots of 1-2
        // px and noise of 3 grey levels, as a full search thresholds it: the outlines of
        // both binaries are the same with and without their specks, which were most of the
        // contours.
        let (w, h) = (1280i32, 720i32);
        let mut state = 2_024_u32;
        let mut next = || {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            state >> 16
        };
        let mut img =
            Mat::new_rows_cols_with_default(h, w, core::CV_8UC1, Scalar::all(128.0)).unwrap();
        for by in (20..h - 40).step_by(37) {
            for bx in (20..w - 40).step_by(41) {
                let side = 6 + (next() % 9) as i32;
                let v = if next() % 2 == 0 { 40.0 } else { 220.0 };
                imgproc::rectangle(
                    &mut img,
                    Rect::new(bx, by, side, side),
                    Scalar::all(v),
                    -1,
                    imgproc::LINE_8,
                    0,
                )
                .unwrap();
            }
        }
        // Specks: 4000 dots of 1 or 2 px, dark and bright, anywhere.
        for _ in 0..4000 {
            let (x, y) = ((next() % w as u32) as i32, (next() % h as u32) as i32);
            let side = 1 + (next() % 2) as i32;
            let v = if next() % 2 == 0 { 60.0 } else { 200.0 };
            imgproc::rectangle(
                &mut img,
                Rect::new(x, y, side, side),
                Scalar::all(v),
                -1,
                imgproc::LINE_8,
                0,
            )
            .unwrap();
        }
        for y in 0..h {
            for v in img.at_row_mut::<u8>(y).unwrap() {
                let n = (next() % 7) as i32 - 3;
                *v = (i32::from(*v) + n).clamp(0, 255) as u8;
            }
        }
        let count = |b: &Mat| {
            let mut c = Vector::<Vector<core::Point>>::new();
            imgproc::find_contours(
                b,
                &mut c,
                imgproc::RETR_LIST,
                imgproc::CHAIN_APPROX_NONE,
                core::Point::new(0, 0),
            )
            .unwrap();
            c.len()
        };
        let detector = Detector::new(&TrackerConfig::robotarium(0.06)).unwrap();
        let (dark, bright) = detector.thresholds(&img).unwrap();
        for binary in [dark, bright] {
            let whole = detector.outlines_of(&binary).unwrap();
            let mut cleaned = binary.try_clone().unwrap();
            let kept = detector.outlines(&mut cleaned).unwrap();
            assert!(whole.rejected.len() > 100, "{}", whole.rejected.len());
            assert_eq!(whole.rejected, kept.rejected);
            let (before, after) = (count(&binary), count(&cleaned));
            assert!(5 * after < 3 * before, "{before} -> {after} contours");
        }
    }

    #[test]
    fn the_thresholds_are_opencvs_adaptive_threshold() {
        // A noisy image with edges (random blocks plus noise), odd sizes, for windows 3, 5,
        // 7 and 11 (the fast path) and 13 (the plain one) and constants 0, 3, 5, 4.5 (rounded
        // down) and 12: the dark threshold equals OpenCV's adaptive threshold of the image,
        // the bright one that of its negative, pixel for pixel.
        let (w, h) = (53i32, 41i32);
        let mut state = 987_654_321u32;
        let mut img =
            Mat::new_rows_cols_with_default(h, w, core::CV_8UC1, Scalar::all(0.0)).unwrap();
        for y in 0..h {
            let row = img.at_row_mut::<u8>(y).unwrap();
            for (x, v) in row.iter_mut().enumerate() {
                state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                let base: u32 = if (x / 5 + y as usize / 7).is_multiple_of(2) {
                    60
                } else {
                    190
                };
                *v = (base + (state >> 16) % 40) as u8;
            }
        }
        let mut negative = Mat::default();
        core::bitwise_not(&img, &mut negative, &core::no_array()).unwrap();
        for (window, constant) in [
            (7u32, 5.0),
            (3, 0.0),
            (7, 4.5),
            (5, 12.0),
            (11, 5.0),
            (13, 3.0),
        ] {
            let config = TrackerConfig {
                threshold_window_px: window,
                threshold_constant: constant,
                ..TrackerConfig::robotarium(0.06)
            };
            let detector = Detector::new(&config).unwrap();
            let (dark, bright) = detector.thresholds(&img).unwrap();
            for (ours, src) in [(&dark, &img), (&bright, &negative)] {
                let mut theirs = Mat::default();
                imgproc::adaptive_threshold(
                    src,
                    &mut theirs,
                    255.0,
                    imgproc::ADAPTIVE_THRESH_MEAN_C,
                    imgproc::THRESH_BINARY_INV,
                    window as i32,
                    constant,
                )
                .unwrap();
                let mut differ = 0;
                for y in 0..h {
                    let (a, b) = (
                        ours.at_row::<u8>(y).unwrap(),
                        theirs.at_row::<u8>(y).unwrap(),
                    );
                    differ += a.iter().zip(b).filter(|(p, q)| p != q).count();
                }
                let marked = (0..h)
                    .map(|y| {
                        ours.at_row::<u8>(y)
                            .unwrap()
                            .iter()
                            .filter(|v| **v == 255)
                            .count()
                    })
                    .sum::<usize>();
                assert_eq!(differ, 0, "window {window}, constant {constant}");
                assert!(marked > 0 && marked < (w * h) as usize, "{marked}");
            }
        }
    }
}
