//! [`CameraCalibration`]: the camera matrix and lens distortion, read from an OpenCV
//! FileStorage file in the format of the testbed tracker's `camera_calib.yml`.
//!
//! The file holds `camera_matrix` (a 3 x 3 `!!opencv-matrix`, `[fx 0 cx; 0 fy cy; 0 0 1]`,
//! pixels, OpenCV pixel centres) and `distortion_coefficients` (1 x N or N x 1, N = 4, 5,
//! 8, 12 or 14, OpenCV order `[k1, k2, p1, p2, k3, ...]`; the plumb-bob model is N = 5);
//! `image_width` and `image_height` are optional and say at which size it was calibrated.
//! Other keys (the calibration tools write a few) are ignored. YAML, XML and JSON
//! FileStorage files all parse (OpenCV tells them apart by their first characters; YAML
//! without the `%YAML:1.0` line is accepted too).

use std::path::Path;

use opencv::core::{self, FileNode, FileStorage, Mat};
use opencv::prelude::*;

use crate::error::{Result, TrackError};

/// The published Robotarium calibration at 1280 x 720, as a `camera_calib.yml`.
pub const ROBOTARIUM_1280X720_YML: &str = include_str!("../data/camera_calib_1280x720.yml");

/// Distortion vector lengths OpenCV accepts.
const DISTORTION_LENGTHS: [usize; 5] = [4, 5, 8, 12, 14];

/// A pinhole camera matrix plus distortion coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraCalibration {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// OpenCV order `[k1, k2, p1, p2, k3, ...]`; 4, 5, 8, 12 or 14 of them.
    pub distortion: Vec<f64>,
    /// The image size the numbers belong to, when the file says (`image_width`,
    /// `image_height`).
    pub image_size_px: Option<[u32; 2]>,
}

impl CameraCalibration {
    /// The published Robotarium calibration (ROBOTARIUM.md section 4) at 1280 x 720, parsed
    /// from [`ROBOTARIUM_1280X720_YML`].
    pub fn robotarium_1280x720() -> Result<CameraCalibration> {
        CameraCalibration::from_yaml(ROBOTARIUM_1280X720_YML, "camera_calib_1280x720.yml")
    }

    /// Reads a `camera_calib.yml` (any OpenCV FileStorage format).
    pub fn load(path: &Path) -> Result<CameraCalibration> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| TrackError::Calibration {
            origin: origin.clone(),
            field: "file",
            reason: e.to_string(),
        })?;
        CameraCalibration::from_yaml(&text, &origin)
    }

    /// Parses FileStorage text; `origin` names it in errors.
    pub fn from_yaml(text: &str, origin: &str) -> Result<CameraCalibration> {
        let bad = |field: &'static str, reason: String| TrackError::Calibration {
            origin: origin.to_string(),
            field,
            reason,
        };
        if text.trim().is_empty() {
            return Err(bad("file", "is empty".into()));
        }
        // From memory OpenCV tells the formats apart by their first characters; a YAML
        // file without its `%YAML:1.0` line (which OpenCV reads from disk by its
        // extension) gets one.
        let start = text.trim_start();
        let text = if start.starts_with('<') || start.starts_with('{') || start.starts_with("%YAML")
        {
            text.to_string()
        } else if start.starts_with("---") {
            format!("%YAML:1.0\n{start}")
        } else {
            format!("%YAML:1.0\n---\n{text}")
        };
        let flags = core::FileStorage_Mode::READ as i32 | core::FileStorage_Mode::MEMORY as i32;
        let fs = FileStorage::new(&text, flags, "").map_err(|e| {
            bad(
                "file",
                format!("not an OpenCV FileStorage file: {}", e.message),
            )
        })?;
        if !fs.is_opened()? {
            return Err(bad("file", "not an OpenCV FileStorage file".into()));
        }
        let k = read_matrix(&fs, "camera_matrix").map_err(|r| bad("camera_matrix", r))?;
        if k.rows != 3 || k.cols != 3 {
            return Err(bad(
                "camera_matrix",
                format!("expected a 3 x 3 matrix, got {} x {}", k.rows, k.cols),
            ));
        }
        let at = |r: usize, c: usize| k.data[r * 3 + c];
        if at(0, 0) <= 0.0 || at(1, 1) <= 0.0 {
            return Err(bad(
                "camera_matrix",
                format!(
                    "focal lengths must be > 0, got fx {} fy {}",
                    at(0, 0),
                    at(1, 1)
                ),
            ));
        }
        if at(0, 1) != 0.0 || at(1, 0) != 0.0 || [at(2, 0), at(2, 1), at(2, 2)] != [0.0, 0.0, 1.0] {
            return Err(bad(
                "camera_matrix",
                format!(
                    "expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew), got {:?}",
                    k.data
                ),
            ));
        }
        let d = read_matrix(&fs, "distortion_coefficients")
            .map_err(|r| bad("distortion_coefficients", r))?;
        if d.rows != 1 && d.cols != 1 || !DISTORTION_LENGTHS.contains(&d.data.len()) {
            return Err(bad(
                "distortion_coefficients",
                format!(
                    "expected a 1 x N vector with N in {DISTORTION_LENGTHS:?}, got {} x {}",
                    d.rows, d.cols
                ),
            ));
        }
        let width = read_size(&fs, "image_width").map_err(|r| bad("image_width", r))?;
        let height = read_size(&fs, "image_height").map_err(|r| bad("image_height", r))?;
        let image_size_px = match (width, height) {
            (Some(w), Some(h)) => Some([w, h]),
            (None, None) => None,
            (Some(_), None) => {
                return Err(bad("image_height", "missing (image_width is set)".into()));
            }
            (None, Some(_)) => {
                return Err(bad("image_width", "missing (image_height is set)".into()));
            }
        };
        Ok(CameraCalibration {
            fx_px: at(0, 0),
            fy_px: at(1, 1),
            cx_px: at(0, 2),
            cy_px: at(1, 2),
            distortion: d.data,
            image_size_px,
        })
    }

    /// The calibration as `camera_calib.yml` text (what [`CameraCalibration::from_yaml`]
    /// reads back).
    #[must_use]
    pub fn to_yaml(&self) -> String {
        let mut out = String::from("%YAML:1.0\n---\n");
        if let Some([w, h]) = self.image_size_px {
            out += &format!("image_width: {w}\nimage_height: {h}\n");
        }
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let k = [
            self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0,
        ];
        out += &format!(
            "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {} ]\n",
            list(&k)
        );
        out += &format!(
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: {}\n   dt: d\n   data: [ {} ]\n",
            self.distortion.len(),
            list(&self.distortion)
        );
        out
    }

    /// The same camera for a `width_px x height_px` image: focal lengths scale, the
    /// principal point scales about pixel edges (`cx' = (cx + 0.5) s - 0.5`), distortion
    /// (in normalized coordinates) stays. Right for a sensor read out whole at another
    /// size, wrong for a cropped mode.
    #[must_use]
    pub fn scaled_to(&self, width_px: u32, height_px: u32) -> CameraCalibration {
        let Some([w, h]) = self.image_size_px else {
            return CameraCalibration {
                image_size_px: Some([width_px, height_px]),
                ..self.clone()
            };
        };
        let sx = f64::from(width_px) / f64::from(w.max(1));
        let sy = f64::from(height_px) / f64::from(h.max(1));
        CameraCalibration {
            fx_px: self.fx_px * sx,
            fy_px: self.fy_px * sy,
            cx_px: (self.cx_px + 0.5) * sx - 0.5,
            cy_px: (self.cy_px + 0.5) * sy - 0.5,
            distortion: self.distortion.clone(),
            image_size_px: Some([width_px, height_px]),
        }
    }

    /// The camera matrix as a 3 x 3 `CV_64F` Mat.
    pub(crate) fn camera_matrix_mat(&self) -> Result<Mat> {
        Ok(Mat::from_slice_2d(&[
            [self.fx_px, 0.0, self.cx_px],
            [0.0, self.fy_px, self.cy_px],
            [0.0, 0.0, 1.0],
        ])?)
    }

    /// The distortion coefficients as a 1 x N `CV_64F` Mat.
    pub(crate) fn distortion_mat(&self) -> Result<Mat> {
        Ok(Mat::from_slice(&self.distortion)?.try_clone()?)
    }
}

struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

fn node(fs: &FileStorage, key: &str) -> std::result::Result<Option<FileNode>, String> {
    let n = fs.get(key).map_err(|e| e.message)?;
    Ok((!n.empty().map_err(|e| e.message)? && !n.is_none().map_err(|e| e.message)?).then_some(n))
}

fn read_matrix(fs: &FileStorage, key: &str) -> std::result::Result<Matrix, String> {
    let n = node(fs, key)?.ok_or("missing")?;
    let m = n
        .mat()
        .map_err(|e| format!("not an !!opencv-matrix: {}", e.message))?;
    if m.empty() {
        return Err("not an !!opencv-matrix (empty)".into());
    }
    if m.channels() != 1 {
        return Err(format!("expected one channel, got {}", m.channels()));
    }
    let mut m64 = Mat::default();
    m.convert_to(&mut m64, core::CV_64F, 1.0, 0.0)
        .map_err(|e| e.message)?;
    let (rows, cols) = (m64.rows() as usize, m64.cols() as usize);
    let mut data = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            data.push(
                *m64.at_2d::<f64>(r as i32, c as i32)
                    .map_err(|e| e.message)?,
            );
        }
    }
    if let Some(v) = data.iter().find(|v| !v.is_finite()) {
        return Err(format!("{v} is not finite"));
    }
    Ok(Matrix { rows, cols, data })
}

fn read_size(fs: &FileStorage, key: &str) -> std::result::Result<Option<u32>, String> {
    let Some(n) = node(fs, key)? else {
        return Ok(None);
    };
    if !n.is_int().map_err(|e| e.message)? {
        return Err("expected a whole number of pixels".into());
    }
    let v = n.to_i32().map_err(|e| e.message)?;
    u32::try_from(v)
        .ok()
        .filter(|v| *v > 0)
        .map(Some)
        .ok_or_else(|| format!("{v} must be > 0"))
}
