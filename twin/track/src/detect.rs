//! ArUco detection with OpenCV (contrib `aruco`, OpenCV 4.6): ids and rough corners.
//!
//! One pass per marker family: when the robot and reference dictionaries are of the same
//! family (DICT_4X4_50 and DICT_4X4_100), one pass with the larger finds both, since the
//! smaller is its prefix and both correct one bit error. The detector is tuned for small
//! markers (12 px): one adaptive-threshold window, small minimum perimeter, no corner
//! refinement (the crate's own edge fit does that, see `refine`).

use opencv::aruco::{self, DetectorParameters, PREDEFINED_DICTIONARY_NAME as Name};
use opencv::core::{self, Mat, Point2f, Ptr, Rect, Scalar, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use crate::config::{Dictionary, TrackerConfig};
use crate::decode::Codes;
use crate::error::{Result, TrackError};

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
    /// searched instead, as [`Detector::detect_bright_searched`] searches a frame. `noisy`: whether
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
    /// of this frame): the band searched as [`Detector::detect_searched`] searches a frame, and its
    /// negative as [`Detector::detect_bright_searched`] does (those outlines after the band's own,
    /// as rejected); corners in the frame's pixels. Also whether the band is noisy (see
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

    /// Every marker found in a frame (8-bit grey) and the rejected outlines, unsorted,
    /// `searched` being the frame smoothed as it should be ([`Detector::smoothed`], by
    /// `smoothing_px` when noisy, see [`Detector::is_noisy`]): a full search and its
    /// negative ([`Detector::detect_bright_searched`]) smooth it once.
    pub fn detect_searched(&self, searched: &Mat) -> Result<Detections> {
        self.detect_in(searched, frame_side(searched))
    }

    /// The outlines of bright squares in a frame (`searched`, smoothed as for
    /// [`Detector::detect_searched`]): the search run on the negative image.
    /// Under blur a small marker's thin black border rarely closes into an outline, while
    /// its white margin (paper on the robot or the floor) still does. Everything found
    /// here is returned as rejected (OpenCV's readings of the negative mean nothing).
    pub fn detect_bright_searched(&self, searched: &Mat) -> Result<Detections> {
        let mut negative = Mat::default();
        core::bitwise_not(searched, &mut negative, &core::no_array())?;
        let mut found = self.detect_in(&negative, frame_side(searched))?;
        let read: Vec<(usize, [[f64; 2]; 4])> = found
            .accepted
            .drain(..)
            .map(|(pass, m)| (pass, m.corners_px))
            .collect();
        found.rejected.extend(read);
        Ok(found)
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

/// Frames noisier than this (grey levels) are smoothed before the outline search.
const NOISY_GREY_LEVELS: f64 = 1.0;

/// The frame's pixel noise, grey levels: the median absolute difference between a pixel
/// and the mean of its four neighbours, on every fourth pixel of every fourth row, scaled
/// to a Gaussian's sigma (`/ 0.6745`, and `sqrt(1 + 1/4)` for the neighbours' share). Flat
/// floor dominates any frame, so edges hardly move the median.
pub fn noise_level(gray: &Mat) -> Result<f64> {
    let (w, h) = (gray.cols() as usize, gray.rows() as usize);
    let step = gray.mat_step().first().copied().unwrap_or(0);
    let data = gray.data_bytes()?;
    let mut diffs: Vec<i32> = Vec::with_capacity((w / 4) * (h / 4));
    for y in (1..h.saturating_sub(1)).step_by(4) {
        for x in (1..w.saturating_sub(1)).step_by(4) {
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
