//! [`Tracker`]: one frame in, every robot's pose out. The stages, each timed
//! ([`StageTimes`]):
//!
//! ```text
//! convert -> detect -> refine -> undistort -> arena -> poses
//! ```

use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

use opencv::calib3d;
use opencv::core::{self, Mat, Point2d, Rect, TermCriteria};
use opencv::prelude::*;

use crate::calib::CameraCalibration;
use crate::candidates::{Read, mean_side, mean4, read_candidates};
use crate::config::TrackerConfig;
use crate::decode::Hint;
use crate::detect::{Detector, RawMarker};
use crate::error::{Result, TrackError};
use crate::geometry::{self, Homography};
use crate::output::{ArenaStatus, PoseQuality, StageTimes, TrackedFrame, TrackedPose};
use crate::refine::{GrayView, refine_corners};
use crate::source::Frame;

/// The calibration for one image size, as OpenCV wants it.
struct Lens {
    size_px: [u32; 2],
    camera_matrix: Mat,
    distortion: Mat,
}

/// The image-to-arena map of the last frame that showed enough reference markers.
#[derive(Debug, Clone, Copy)]
struct ArenaFit {
    /// Normalized undistorted image -> floor (z = 0), metres.
    floor_from_image: Homography,
    camera_centre_m: [f64; 3],
}

/// A marker after refinement and undistortion.
struct Marker {
    id: u32,
    corners_px: [[f64; 2]; 4],
    /// Normalized, undistorted image coordinates.
    corners: [[f64; 2]; 4],
    side_px: f64,
    refined: bool,
}

/// A marker of the last frame, followed into the next one (`Codes::follow`).
#[derive(Debug, Clone)]
struct Followed {
    id: u32,
    corners_px: [[f64; 2]; 4],
    /// Its corners the frame before, for the velocity.
    before_px: Option<[[f64; 2]; 4]>,
    hint: Option<Hint>,
    /// Its pixels in the last frame.
    patch: Option<Patch>,
    /// The mean squared difference (grey levels squared a pixel) of its patch's best
    /// match the last time it was fitted: the two frames' noise, for [`CARRY_SSD_RATIO`].
    fitted_match_ssd: Option<f64>,
}

/// A reference marker (fixed to the floor) is not fitted again outside its turn to be
/// ranked ([`VERIFY_EVERY`]) when its last frame's pixels match this frame's where they
/// were (the best shift within [`CARRY_SHIFT_PX`]) and as closely as the frames' noise
/// allows (mean squared difference at most this many times that of its last fit's
/// match, plus [`CARRY_SSD_FLOOR`]): its corners are carried. Anything that moves it or
/// covers part of it (a hand, a robot's edge, the camera knocked) changes the match, and
/// it is fitted as every other marker is.
const CARRY_SSD_RATIO: f64 = 1.5;
/// See [`CARRY_SSD_RATIO`], grey levels squared.
const CARRY_SSD_FLOOR: f64 = 2.0;
/// See [`CARRY_SSD_RATIO`], pixels.
const CARRY_SHIFT_PX: f64 = 0.25;

/// A marker's pixels in the frame it was read in (its outline's bounding box grown by
/// [`PATCH_GROW_PX`]), matched in the next frame to put the predicted outline where the
/// marker moved before the fit: from the second frame on, before any velocity is known,
/// a robot at 0.2 m/s is 2 px (a cell) from where it was, and the fit from there takes
/// twice the evaluations and can settle a cell off.
#[derive(Debug, Clone)]
struct Patch {
    x0: i32,
    y0: i32,
    w: i32,
    h: i32,
    data: Vec<u8>,
}

/// How far the patch's box reaches beyond the outline, pixels (into the quiet zone).
const PATCH_GROW_PX: f64 = 2.0;
/// Farthest the patch is searched from where the marker is predicted, pixels each way (a
/// robot at 0.2 m/s moves 2 px a frame at 30 Hz).
const MATCH_REACH_PX: i32 = 3;

impl Patch {
    fn cut(view: &GrayView<'_>, c: &[[f64; 2]; 4]) -> Option<Patch> {
        let lo = |k: usize| c.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min) - PATCH_GROW_PX;
        let hi =
            |k: usize| c.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) + PATCH_GROW_PX;
        let (x0, y0) = (lo(0).floor() as i32, lo(1).floor() as i32);
        let (x1, y1) = (hi(0).ceil() as i32, hi(1).ceil() as i32);
        let inside = x0 >= 0 && y0 >= 0 && x1 < view.width as i32 && y1 < view.height as i32;
        if !inside || x1 <= x0 || y1 <= y0 {
            return None;
        }
        let (w, h) = (x1 - x0, y1 - y0);
        let mut data = Vec::with_capacity((w * h) as usize);
        for y in y0..y1 {
            let row = y as usize * view.step + x0 as usize;
            data.extend_from_slice(&view.data[row..row + w as usize]);
        }
        Some(Patch { x0, y0, w, h, data })
    }

    /// The shift (pixels) that matches the patch to `view` best (least sum of squared
    /// differences) within [`MATCH_REACH_PX`] of `guess` (rounded), sub-pixel by a
    /// parabola through the least and its neighbours on each axis; `None` near the
    /// image's edge. With it, the least mean squared difference (grey levels squared a
    /// pixel).
    fn best_shift(&self, view: &GrayView<'_>, guess: [f64; 2]) -> Option<([f64; 2], f64)> {
        let r = MATCH_REACH_PX;
        let (gx, gy) = (guess[0].round() as i32, guess[1].round() as i32);
        let (x0, y0) = (self.x0 + gx - r, self.y0 + gy - r);
        let fits = x0 >= 0
            && y0 >= 0
            && x0 + self.w + 2 * r <= view.width as i32
            && y0 + self.h + 2 * r <= view.height as i32;
        if !fits {
            return None;
        }
        let side = (2 * r + 1) as usize;
        let mut ssd = vec![0u64; side * side];
        let w = self.w as usize;
        for (j, row) in self.data.chunks_exact(w).enumerate() {
            for sy in 0..side {
                let at = (y0 as usize + j + sy) * view.step + x0 as usize;
                let line = &view.data[at..at + w + side - 1];
                for sx in 0..side {
                    let d: u32 = row
                        .iter()
                        .zip(&line[sx..sx + w])
                        .map(|(&a, &b)| {
                            let e = u32::from(a.abs_diff(b));
                            e * e
                        })
                        .sum();
                    ssd[sy * side + sx] += u64::from(d);
                }
            }
        }
        let best = (0..ssd.len()).min_by_key(|&i| ssd[i])?;
        let (bx, by) = (best % side, best / side);
        let at = |x: usize, y: usize| ssd[y * side + x] as f64;
        let vertex = |lo: f64, mid: f64, hi: f64| {
            let curve = lo - 2.0 * mid + hi;
            if curve > 0.0 {
                (0.5 * (lo - hi) / curve).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        };
        let fx = if bx > 0 && bx + 1 < side {
            vertex(at(bx - 1, by), at(bx, by), at(bx + 1, by))
        } else {
            0.0
        };
        let fy = if by > 0 && by + 1 < side {
            vertex(at(bx, by - 1), at(bx, by), at(bx, by + 1))
        } else {
            0.0
        };
        let shift = [
            f64::from(gx - r) + bx as f64 + fx,
            f64::from(gy - r) + by as f64 + fy,
        ];
        Some((shift, at(bx, by) / self.data.len() as f64))
    }
}

impl Followed {
    /// Where it should be in the next frame: moved on at its last velocity.
    fn predicted_px(&self) -> [[f64; 2]; 4] {
        let Some(b) = self.before_px else {
            return self.corners_px;
        };
        std::array::from_fn(|k| {
            let c = self.corners_px[k];
            [2.0 * c[0] - b[k][0], 2.0 * c[1] - b[k][1]]
        })
    }
}

/// Tracks robots in frames of one fixed camera.
pub struct Tracker {
    config: TrackerConfig,
    calibration: CameraCalibration,
    lens: Option<Lens>,
    detector: Detector,
    arena: Option<ArenaFit>,
    frames_since_fit: u64,
    /// Robots seen so far (the expected set when the config names none).
    seen: BTreeSet<u32>,
    /// The last frame's markers (the prior: followed first in the next frame).
    followed: Vec<Followed>,
    /// Whether the last band or full frame searched was noisy (windows are smoothed as it).
    noisy: bool,
    /// The band of rows the next rolling search searches.
    next_band: u32,
    /// The last frame's missing robots.
    last_missing: Vec<u32>,
    /// Frames tracked so far (which followed markers are ranked in this one).
    frames: u64,
}

/// A followed marker's id is ranked against every code (`Codes::follow` with `verify`)
/// once every this many frames, the followed markers taking turns (a quarter of them a
/// frame), and whenever its fit's residual jumps (`decode::MAX_RMS_JUMP`); in between the
/// fit of its own pattern alone keeps it.
const VERIFY_EVERY: u64 = 4;

impl Tracker {
    /// Checks the config and prepares the detector.
    pub fn new(calibration: CameraCalibration, config: TrackerConfig) -> Result<Tracker> {
        config.validate()?;
        if let Some(n) = config.opencv_threads {
            core::set_num_threads(i32::try_from(n).unwrap_or(i32::MAX))?;
        }
        Ok(Tracker {
            detector: Detector::new(&config)?,
            config,
            calibration,
            lens: None,
            arena: None,
            frames_since_fit: 0,
            seen: BTreeSet::new(),
            followed: Vec::new(),
            noisy: false,
            next_band: 0,
            last_missing: Vec::new(),
            frames: 0,
        })
    }

    #[must_use]
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Tracks one frame. Errors only for a frame that is not an 8-bit image or whose
    /// aspect ratio does not match the calibration's; everything about markers is in the
    /// returned [`TrackedFrame`].
    ///
    /// Until the arena has been fitted, and always with [`TrackerConfig::full_search_every`]
    /// = 1, each frame is searched in full. After that each frame follows the markers of
    /// the previous frame where they should be, searches windows around those it loses
    /// (as the marker's outline and as its quiet zone's), and searches one band of the
    /// frame's rows in full (a rolling search): the frame is cut into
    /// `full_search_every` bands, each grown down by two marker sides so that any marker
    /// lies whole in one, searched one a frame in turn. A robot that comes into view (or
    /// was hidden) is found within `full_search_every` frames when at rest, one frame more
    /// when it moves into the band just searched, at no extra cost. A frame in which a
    /// marker the last frame saw is neither followed nor found in its window or the band
    /// is searched in full too, in the same call, so that nothing is lost to the prior;
    /// from the next frame that robot is missing and left to the rolling search.
    pub fn track(&mut self, frame: &Frame) -> Result<TrackedFrame> {
        let mut times = StageTimes::default();
        let clock = Instant::now();
        // A grey frame is searched as it is (no copy); others are converted.
        let converted;
        let image = &frame.image;
        let borrow = image.channels() == 1
            && image.depth() == core::CV_8U
            && !image.empty()
            && image.is_continuous();
        let gray = if borrow {
            image
        } else {
            converted = frame.to_gray()?;
            &converted
        };
        self.prepare_lens(frame)?;
        times.convert_s = clock.elapsed().as_secs_f64();

        let bands = self.config.full_search_every;
        let search = if bands > 1 && self.arena.is_some() {
            let band = band_rows(
                self.next_band % bands,
                bands,
                [gray.cols(), gray.rows()],
                self.band_overlap_px(),
            );
            self.next_band = (self.next_band + 1) % bands;
            Search::Band(band)
        } else {
            Search::Full
        };
        let mut out = self.track_gray(frame, gray, search, &mut times)?;
        self.frames += 1;
        self.last_missing.clone_from(&out.missing);
        out.stage_time_s = times;
        Ok(out)
    }

    /// The stages after `convert`, adding to `times`.
    fn track_gray(
        &mut self,
        frame: &Frame,
        gray: &Mat,
        search: Search,
        times: &mut StageTimes,
    ) -> Result<TrackedFrame> {
        let mut clock = Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };
        let mut full = matches!(search, Search::Full);

        // The prior first: each of the last frame's markers fitted where it should be.
        let view = gray_view(gray)?;
        let size = [view.width as i32, view.height as i32];
        let mut refined: Vec<Read> = Vec::new();
        let mut lost: Vec<(u32, Rect)> = Vec::new();
        // Per followed marker, its fit's patch match (`Followed::fitted_match_ssd`).
        let mut match_ssd: Vec<(u32, Option<f64>)> = Vec::new();
        for (i, f) in self.followed.iter().enumerate() {
            let mut predicted = f.predicted_px();
            let verify = (self.frames + i as u64).is_multiple_of(VERIFY_EVERY);
            // The predicted outline moved to where the last frame's pixels match best.
            let guess = sub2(mean4(&predicted), mean4(&f.corners_px));
            let matched = f.patch.as_ref().and_then(|p| p.best_shift(&view, guess));
            if let Some((shift, ssd)) = matched {
                let still = shift[0].hypot(shift[1]) <= CARRY_SHIFT_PX;
                let carried = !verify
                    && still
                    && self.is_reference(f.id)
                    && f.fitted_match_ssd
                        .is_some_and(|b| ssd <= CARRY_SSD_RATIO * b + CARRY_SSD_FLOOR);
                if carried {
                    refined.push((
                        RawMarker {
                            id: f.id,
                            corners_px: f.corners_px,
                        },
                        true,
                        f.hint,
                    ));
                    match_ssd.push((f.id, f.fitted_match_ssd));
                    continue;
                }
                match_ssd.push((f.id, Some(ssd)));
                let d = sub2(shift, guess);
                predicted = predicted.map(|c| [c[0] + d[0], c[1] + d[1]]);
            }
            let codes = self
                .detector
                .codes(self.detector.pass_of(self.is_reference(f.id)));
            // A marker read sharp last frame is read as a full search reads it: edges,
            // then its cells; one the model read (grey cells) goes to the model at once.
            let sharp = f
                .hint
                .is_none()
                .then(|| refine_corners(&view, &predicted))
                .flatten()
                .and_then(|c| codes.read_sharp(&view, &c))
                .filter(|(id, c)| *id == f.id && refine_corners_kept_order(c, &predicted));
            if let Some((id, corners_px)) = sharp {
                refined.push((RawMarker { id, corners_px }, true, None));
                continue;
            }
            match codes.follow(&view, f.id, &predicted, f.hint, verify) {
                Some(r) => refined.push((
                    RawMarker {
                        id: r.id,
                        corners_px: r.corners_px,
                    },
                    true,
                    Some(r.hint),
                )),
                None => lost.extend(search_window(&predicted, size).map(|w| (f.id, w))),
            }
        }
        lap(&mut times.refine_s);

        if let Search::Band(band) = search {
            // The windows of the markers the prior lost, as outlines and then, for those
            // still lost, as quiet zones; then this frame's band.
            for bright in [false, true] {
                lost.retain(|(id, _)| !refined.iter().any(|(m, _, _)| m.id == *id));
                if lost.is_empty() {
                    break;
                }
                let windows: Vec<Rect> = lost.iter().map(|(_, w)| *w).collect();
                let found = self
                    .detector
                    .detect_near(gray, &windows, bright, self.noisy)?;
                lap(&mut times.detect_s);
                read_candidates(&view, &self.detector, &self.config, found, &mut refined);
                lap(&mut times.refine_s);
            }
            let (found, noisy) = self.detector.detect_band(gray, band)?;
            self.noisy = noisy;
            lap(&mut times.detect_s);
            read_candidates(&view, &self.detector, &self.config, found, &mut refined);
            lap(&mut times.refine_s);
            // Nothing the last frame saw may be lost to the prior: a marker (robot or
            // reference) neither followed nor found in its window or the band is looked
            // for in the whole frame, in this call.
            full = self
                .followed
                .iter()
                .any(|f| !refined.iter().any(|(m, _, _)| m.id == f.id));
        }
        if full {
            // The whole frame's dark outlines, then its bright ones (the negative's: quiet
            // zones) when something expected is still missing (`Detector::outlines`);
            // outlines where a marker was read are skipped.
            self.noisy = self.detector.is_noisy(gray)?;
            // Smoothed once for both searches.
            let smoothed = self.detector.smoothed(gray, self.noisy)?;
            let searched = smoothed.as_ref().unwrap_or(gray);
            // Both polarities' binaries in one pass.
            let (mut dark, mut bright) = self.detector.thresholds(searched)?;
            let found = self.detector.outlines(&mut dark)?;
            lap(&mut times.detect_s);
            read_candidates(&view, &self.detector, &self.config, found, &mut refined);
            lap(&mut times.refine_s);
            if self.needs_bright_search(&refined) {
                let bright = self.detector.outlines(&mut bright)?;
                lap(&mut times.detect_s);
                read_candidates(&view, &self.detector, &self.config, bright, &mut refined);
                lap(&mut times.refine_s);
            }
        }

        let markers = self.undistort(&refined)?;
        lap(&mut times.undistort_s);

        let (arena, references_seen) = self.fit_arena(&markers);
        lap(&mut times.arena_s);

        let mut out = self.poses(frame, &markers, arena, references_seen);
        out.full_search = full;
        out.band_rows_px = match search {
            Search::Full => None,
            Search::Band(b) => Some([b.y as u32, (b.y + b.height) as u32]),
        };
        self.followed = self.next_prior(&view, &refined, &match_ssd);
        lap(&mut times.poses_s);
        Ok(out)
    }

    /// How far each band reaches into the next, pixels: two sides of the largest marker
    /// followed and 6 px (a marker with its quiet zone, turned 45 degrees, and OpenCV's
    /// distance from the image's border), so that every marker lies whole in some band.
    fn band_overlap_px(&self) -> i32 {
        let side = self
            .followed
            .iter()
            .map(|f| mean_side(&f.corners_px))
            .fold(DEFAULT_SIDE_PX, f64::max);
        (2.0 * side + 6.0).ceil() as i32
    }

    /// The markers read this frame (ids read once), with their corners the frame before.
    fn next_prior(
        &self,
        view: &GrayView<'_>,
        read: &[Read],
        match_ssd: &[(u32, Option<f64>)],
    ) -> Vec<Followed> {
        let mut count: BTreeMap<u32, usize> = BTreeMap::new();
        for (m, _, _) in read {
            *count.entry(m.id).or_default() += 1;
        }
        read.iter()
            .filter(|(m, _, _)| count[&m.id] == 1)
            .map(|(m, _, hint)| Followed {
                id: m.id,
                corners_px: m.corners_px,
                before_px: self
                    .followed
                    .iter()
                    .find(|f| f.id == m.id)
                    .map(|f| f.corners_px),
                hint: *hint,
                patch: Patch::cut(view, &m.corners_px),
                fitted_match_ssd: match_ssd
                    .iter()
                    .find(|(id, _)| *id == m.id)
                    .and_then(|(_, s)| *s),
            })
            .collect()
    }

    /// Whether a full search should look for bright outlines too: when the arena cannot be
    /// fitted (fewer than four reference markers read and no earlier fit) or an expected
    /// robot (the configured ones, or those of the last frame) was not read.
    fn needs_bright_search(&self, read: &[Read]) -> bool {
        let ids: BTreeSet<u32> = read.iter().map(|(m, _, _)| m.id).collect();
        let references = ids.iter().filter(|id| self.is_reference(**id)).count();
        let arena_missing = references < 4 && self.arena.is_none();
        let robot_missing = match &self.config.robot_ids {
            Some(expected) => expected.iter().any(|id| !ids.contains(id)),
            // Seen so far and not missing in the last frame: tracked in the last frame.
            None => self
                .seen
                .iter()
                .any(|id| !self.last_missing.contains(id) && !ids.contains(id)),
        };
        arena_missing || robot_missing
    }

    fn is_reference(&self, id: u32) -> bool {
        self.config.reference_markers.iter().any(|r| r.id == id)
    }

    /// The calibration for this frame's size (rescaled when the calibration is for
    /// another size of the same aspect ratio).
    fn prepare_lens(&mut self, frame: &Frame) -> Result<()> {
        let size = frame.size_px();
        if self.lens.as_ref().is_some_and(|l| l.size_px == size) {
            return Ok(());
        }
        let calib = match self.calibration.image_size_px {
            Some(cal) if cal != size => {
                let aspect = |s: [u32; 2]| f64::from(s[0]) / f64::from(s[1].max(1));
                if (aspect(cal) / aspect(size) - 1.0).abs() > 0.01 {
                    return Err(TrackError::Frame {
                        index: frame.index,
                        reason: format!(
                            "{} x {} px does not have the aspect ratio of the calibration's {} x {}",
                            size[0], size[1], cal[0], cal[1]
                        ),
                    });
                }
                self.calibration.scaled_to(size[0], size[1])
            }
            _ => self.calibration.clone(),
        };
        self.lens = Some(Lens {
            size_px: size,
            camera_matrix: calib.camera_matrix_mat()?,
            distortion: calib.distortion_mat()?,
        });
        Ok(())
    }

    /// All corners through the inverse lens model at once.
    fn undistort(&self, markers: &[Read]) -> Result<Vec<Marker>> {
        let Some(lens) = &self.lens else {
            return Ok(Vec::new());
        };
        if markers.is_empty() {
            return Ok(Vec::new());
        }
        let pts: Vec<Point2d> = markers
            .iter()
            .flat_map(|(m, _, _)| m.corners_px.map(|c| Point2d::new(c[0], c[1])))
            .collect();
        let src = Mat::from_slice(&pts)?;
        let mut dst = Mat::default();
        let criteria =
            TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 50, 1e-12)?;
        calib3d::undistort_points_iter(
            &src,
            &mut dst,
            &lens.camera_matrix,
            &lens.distortion,
            &core::no_array(),
            &core::no_array(),
            criteria,
        )?;
        let norm: &[Point2d] = dst.data_typed()?;
        Ok(markers
            .iter()
            .enumerate()
            .map(|(i, (m, refined, _))| {
                let side_px = mean_side(&m.corners_px);
                Marker {
                    id: m.id,
                    corners_px: m.corners_px,
                    corners: std::array::from_fn(|k| [norm[4 * i + k].x, norm[4 * i + k].y]),
                    side_px,
                    refined: *refined,
                }
            })
            .collect())
    }

    /// Fits the floor homography to the reference markers seen (each seen once), or keeps
    /// the last one.
    fn fit_arena(&mut self, markers: &[Marker]) -> (ArenaStatus, Vec<u32>) {
        let mut counts: BTreeMap<u32, (usize, [f64; 2])> = BTreeMap::new();
        for m in markers.iter().filter(|m| self.is_reference(m.id)) {
            if let Some(centre) = quad_centre(&m.corners) {
                let e = counts.entry(m.id).or_insert((0, centre));
                e.0 += 1;
            }
        }
        let seen: Vec<(u32, [f64; 2])> = counts
            .into_iter()
            .filter(|(_, (n, _))| *n == 1)
            .map(|(id, (_, c))| (id, c))
            .collect();
        let ids: Vec<u32> = seen.iter().map(|(id, _)| *id).collect();
        let floor: Vec<[f64; 2]> = seen
            .iter()
            .filter_map(|(id, _)| self.config.reference_markers.iter().find(|r| r.id == *id))
            .map(|r| r.position_m)
            .collect();
        let image: Vec<[f64; 2]> = seen.iter().map(|(_, c)| *c).collect();
        let fit = Homography::fit(&floor, &image).and_then(|image_from_floor| {
            let floor_from_image = image_from_floor.inverse()?;
            let camera_centre_m = geometry::camera_centre_m(&image_from_floor)?;
            Some(ArenaFit {
                floor_from_image,
                camera_centre_m,
            })
        });
        if let Some(fit) = fit {
            let sq: f64 = floor
                .iter()
                .zip(&image)
                .filter_map(|(f, i)| {
                    let p = fit.floor_from_image.apply(*i)?;
                    Some((p[0] - f[0]).powi(2) + (p[1] - f[1]).powi(2))
                })
                .sum();
            self.arena = Some(fit);
            self.frames_since_fit = 0;
            let residual_m = (sq / floor.len() as f64).sqrt();
            return (
                ArenaStatus::Fitted {
                    references: floor.len(),
                    residual_m,
                },
                ids,
            );
        }
        if self.arena.is_some() {
            self.frames_since_fit += 1;
            let held = ArenaStatus::Held {
                frames_since_fit: self.frames_since_fit,
            };
            return (held, ids);
        }
        (ArenaStatus::Unknown, ids)
    }

    /// Robot markers -> poses; the expected robots without one are missing.
    fn poses(
        &mut self,
        frame: &Frame,
        markers: &[Marker],
        arena: ArenaStatus,
        references_seen: Vec<u32>,
    ) -> TrackedFrame {
        let mut by_id: BTreeMap<u32, Vec<&Marker>> = BTreeMap::new();
        for m in markers.iter().filter(|m| self.config.is_robot_id(m.id)) {
            by_id.entry(m.id).or_default().push(m);
        }
        self.seen.extend(by_id.keys().copied());
        let duplicate_ids: Vec<u32> = by_id
            .iter()
            .filter(|(_, v)| v.len() > 1)
            .map(|(id, _)| *id)
            .collect();
        let mut poses = Vec::new();
        if let Some(fit) = self.arena {
            for (id, found) in &by_id {
                if let [m] = found.as_slice()
                    && let Some(pose) = self.pose(*id, m, &fit, frame.t_s)
                {
                    poses.push(pose);
                }
            }
        }
        let expected: Vec<u32> = match &self.config.robot_ids {
            Some(ids) => ids.clone(),
            None => self.seen.iter().copied().collect(),
        };
        let missing = expected
            .into_iter()
            .filter(|id| {
                poses
                    .binary_search_by_key(id, |p: &TrackedPose| p.id)
                    .is_err()
            })
            .collect();
        TrackedFrame {
            index: frame.index,
            t_s: frame.t_s,
            arena,
            camera_centre_m: self.arena.map(|a| a.camera_centre_m),
            poses,
            missing,
            duplicate_ids,
            references_seen,
            full_search: true,
            band_rows_px: None,
            stage_time_s: StageTimes::default(),
        }
    }

    /// A marker's corners to the floor, lifted to the marker height, fitted with a square.
    fn pose(&self, id: u32, m: &Marker, fit: &ArenaFit, t_s: f64) -> Option<TrackedPose> {
        let mut corners_m = [[0.0; 2]; 4];
        for (k, c) in m.corners.iter().enumerate() {
            let floor = fit.floor_from_image.apply(*c)?;
            corners_m[k] =
                geometry::lift_to_height(floor, fit.camera_centre_m, self.config.marker_height_m);
        }
        let sq = geometry::square_pose(&corners_m, self.config.marker_side_m);
        let finite = sq.centre_m.iter().all(|v| v.is_finite()) && sq.theta_rad.is_finite();
        finite.then_some(TrackedPose {
            id,
            x_m: sq.centre_m[0],
            y_m: sq.centre_m[1],
            theta_rad: twin_control::wrap_angle(sq.theta_rad),
            t_s,
            quality: PoseQuality {
                side_px: m.side_px,
                residual_m: sq.residual_m,
                refined: m.refined,
            },
            corners_px: m.corners_px,
        })
    }
}

/// What a frame searches besides following the last frame's markers.
#[derive(Debug, Clone, Copy)]
enum Search {
    /// The whole frame.
    Full,
    /// The windows around the markers the prior lost and one band of rows.
    Band(Rect),
}

/// The side assumed for the band overlap before any marker is followed, pixels (twice a
/// marker under the testbed's camera).
const DEFAULT_SIDE_PX: f64 = 24.0;

/// Band `index` of `bands` of an image of `size_px`: rows `index * h / bands` to
/// `(index + 1) * h / bands`, grown down by `overlap_px`, clipped to the image; the bands'
/// first rows cut the image into equal parts, so any marker no taller than `overlap_px`
/// lies whole in the band of its top row.
fn band_rows(index: u32, bands: u32, size_px: [i32; 2], overlap_px: i32) -> Rect {
    let [w, h] = size_px;
    let row = |i: u32| (i64::from(i) * i64::from(h) / i64::from(bands.max(1))) as i32;
    let y0 = row(index);
    let y1 = (row(index + 1) + overlap_px).min(h);
    Rect::new(0, y0, w, (y1 - y0).max(0))
}

/// The window searched for a marker in the next frame: its bounding box grown by a side
/// and 6 px (a robot at 0.2 m/s moves about 2 px a frame at 30 Hz), clipped to the image.
fn search_window(c: &[[f64; 2]; 4], size_px: [i32; 2]) -> Option<Rect> {
    let grow = mean_side(c) + 6.0;
    let lo = |k: usize| c.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min) - grow;
    let hi = |k: usize| c.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) + grow;
    let x0 = (lo(0).floor() as i32).max(0);
    let y0 = (lo(1).floor() as i32).max(0);
    let x1 = (hi(0).ceil() as i32).min(size_px[0]);
    let y1 = (hi(1).ceil() as i32).min(size_px[1]);
    (x1 - x0 >= 8 && y1 - y0 >= 8).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}

/// Whether `read`'s first corner is `predicted`'s (within half its side): the marker read
/// the same way up as it was followed.
fn refine_corners_kept_order(read: &[[f64; 2]; 4], predicted: &[[f64; 2]; 4]) -> bool {
    let d = (read[0][0] - predicted[0][0]).hypot(read[0][1] - predicted[0][1]);
    d < 0.5 * mean_side(predicted)
}

/// The projective centre of a quadrilateral: where its diagonals cross.
fn quad_centre(c: &[[f64; 2]; 4]) -> Option<[f64; 2]> {
    let d1 = [c[2][0] - c[0][0], c[2][1] - c[0][1]];
    let d2 = [c[3][0] - c[1][0], c[3][1] - c[1][1]];
    let det = d1[0] * d2[1] - d1[1] * d2[0];
    if det.abs() < 1e-18 {
        return None;
    }
    let w = [c[1][0] - c[0][0], c[1][1] - c[0][1]];
    let t = (w[0] * d2[1] - w[1] * d2[0]) / det;
    Some([c[0][0] + t * d1[0], c[0][1] + t * d1[1]])
}

fn sub2(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Borrows an 8-bit grey Mat's pixels.
fn gray_view(gray: &Mat) -> Result<GrayView<'_>> {
    let step = gray.mat_step().first().copied().unwrap_or(0);
    Ok(GrayView {
        data: gray.data_bytes()?,
        width: gray.cols() as usize,
        height: gray.rows() as usize,
        step,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tracker_runs_opencv_on_its_threads_and_zero_is_refused() {
        let calib = CameraCalibration::robotarium_1280x720().unwrap();
        let zero = TrackerConfig {
            opencv_threads: Some(0),
            ..TrackerConfig::robotarium(0.06)
        };
        assert!(matches!(
            Tracker::new(calib.clone(), zero),
            Err(TrackError::Config {
                field: "opencv_threads",
                ..
            })
        ));
        let config = TrackerConfig::robotarium(0.06);
        assert_eq!(config.opencv_threads, Some(1));
        Tracker::new(calib, config).unwrap();
        assert_eq!(core::get_num_threads().unwrap(), 1);
    }

    #[test]
    fn the_bands_cover_the_frame_and_each_marker_lies_whole_in_one() {
        for (bands, h, overlap) in [
            (10u32, 720i32, 30i32),
            (3, 720, 30),
            (7, 101, 12),
            (1, 720, 30),
        ] {
            let rows: Vec<Rect> = (0..bands)
                .map(|i| band_rows(i, bands, [1280, h], overlap))
                .collect();
            assert!(
                rows.iter()
                    .all(|r| r.x == 0 && r.width == 1280 && r.y >= 0 && r.y + r.height <= h)
            );
            // Any span of `overlap` rows inside the image lies whole in some band.
            for top in 0..=h - overlap {
                assert!(
                    rows.iter()
                        .any(|r| r.y <= top && top + overlap <= r.y + r.height),
                    "{bands} bands of {h} rows: rows {top}..{} in none",
                    top + overlap
                );
            }
        }
    }
}
