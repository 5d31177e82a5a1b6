//! Sub-pixel marker corners from the marker's four outer edges.
//!
//! ArUco's corners come from a polygon fitted to a thresholded contour: good to about half
//! a pixel, and a 36 mm marker is only about 12 px across in the testbed's camera. Here
//! each outer edge of the marker (black border against the white quiet zone) is located
//! along many short normals; a line is fitted to those points and the corners are the
//! intersections of neighbouring lines. Along each normal the edge position is found by the
//! area rule, `e = s_1 - integral_{s_0}^{s_1} (I - b) / (w - b) ds`, with `b` and `w` the
//! black and white levels read at the middle of the border cell and of the quiet zone: for
//! any symmetric blur this is the true edge, with no sub-pixel phase bias. Intensities are
//! linearised (sRGB -> linear) first, since optics and the renderer blend in linear light.

/// An 8-bit grey image borrowed from a Mat: `rows` rows of `step` bytes.
#[derive(Debug, Clone, Copy)]
pub struct GrayView<'a> {
    pub data: &'a [u8],
    pub width: usize,
    pub height: usize,
    pub step: usize,
}

/// sRGB code value -> linear light in 0..=1.
pub fn linear_lut() -> &'static [f32; 256] {
    static LUT: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        std::array::from_fn(|i| {
            let c = i as f32 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        })
    })
}

impl GrayView<'_> {
    /// Bilinear sample in linear light at pixel coordinates (OpenCV: integers are pixel
    /// centres); `None` outside the image.
    #[inline]
    pub fn sample(&self, x: f64, y: f64) -> Option<f32> {
        if !(x >= 0.0 && y >= 0.0) {
            return None;
        }
        // Truncation is the floor here (both are at least 0), without a call into libm;
        // through `i64`, one instruction each way (`f64 -> usize` and back are several
        // without AVX-512; a huge coordinate saturates and is refused below).
        let (xi, yi) = (x as i64, y as i64);
        if xi + 1 >= self.width as i64 || yi + 1 >= self.height as i64 {
            return None;
        }
        let (fx, fy) = ((x - xi as f64) as f32, (y - yi as f64) as f32);
        let (x0, y0) = (xi as usize, yi as usize);
        let lut = linear_lut();
        // The two pixels of each row as one slice (one bounds check a row).
        let at = y0 * self.step + x0;
        let (t, b) = (
            self.data.get(at..at + 2)?,
            self.data.get(at + self.step..at + self.step + 2)?,
        );
        let v = |p: u8| lut[usize::from(p)];
        let top = v(t[0]) * (1.0 - fx) + v(t[1]) * fx;
        let bottom = v(b[0]) * (1.0 - fx) + v(b[1]) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }

    /// [`GrayView::sample`] at `base + dir s` for each of `steps` (increasing) into `out`,
    /// the same values; `None` if any point is outside the image. A point's coordinates
    /// are monotone in `s` (IEEE products and sums round monotonically), so when both
    /// ends of the profile are inside, every point between is: the checks are made once a
    /// profile, not once a sample (they were half of a sample's instructions).
    fn profile(&self, base: [f64; 2], dir: [f64; 2], steps: &[f64], out: &mut [f32]) -> Option<()> {
        let out = &mut out[..steps.len()];
        let (&first, &last) = (steps.first()?, steps.last()?);
        let at = |s: f64| [base[0] + dir[0] * s, base[1] + dir[1] * s];
        let ends_inside = [at(first), at(last)]
            .iter()
            .all(|p| self.inside(p[0], p[1]));
        if !ends_inside {
            return None;
        }
        // Every pixel of a point inside is in `data` when its rows are whole.
        if self.data.len() < (self.height - 1) * self.step + self.width {
            for (o, &s) in out.iter_mut().zip(steps) {
                let p = at(s);
                *o = self.sample(p[0], p[1])?;
            }
            return Some(());
        }
        let lut = linear_lut();
        for (o, &s) in out.iter_mut().zip(steps) {
            let p = at(s);
            *o = self.sample_inside(lut, p[0], p[1]);
        }
        Some(())
    }

    /// Whether [`GrayView::sample`] at `(x, y)` is inside the image (not `None`).
    #[inline]
    fn inside(&self, x: f64, y: f64) -> bool {
        x >= 0.0
            && y >= 0.0
            && (x as i64) + 1 < self.width as i64
            && (y as i64) + 1 < self.height as i64
    }

    /// [`GrayView::sample`] at a point inside the image (`inside`) of a view whose rows
    /// are whole in `data`: the same value, without the checks.
    #[inline(always)]
    fn sample_inside(&self, lut: &[f32; 256], x: f64, y: f64) -> f32 {
        let (xi, yi) = (x as i64, y as i64);
        let (fx, fy) = ((x - xi as f64) as f32, (y - yi as f64) as f32);
        let at = yi as usize * self.step + xi as usize;
        let px = &self.data[at..at + self.step + 2];
        let v = |p: u8| lut[usize::from(p)];
        let top = v(px[0]) * (1.0 - fx) + v(px[1]) * fx;
        let bottom = v(px[self.step]) * (1.0 - fx) + v(px[self.step + 1]) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// Samples along each edge (between its corners, ends excluded).
const ALONG: usize = 16;
/// Samples across the edge in each profile.
const ACROSS: usize = 13;
/// Sampling step of the coarse pass, pixels.
const COARSE_STEP_PX: f64 = 0.25;
/// Lowest white-minus-black contrast (linear light) an edge must show.
const MIN_CONTRAST: f32 = 0.08;
/// Farthest a refined corner may move from ArUco's corner, in marker sides (blur pulls
/// ArUco's corners inwards).
const MAX_SHIFT_SIDES: f64 = 0.25;

/// How an edge point is found along a normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// The steepest dark-to-light rise outwards, from a cell inside to 1.5 cells outside.
    Coarse,
    /// The area rule over +-0.6 cells.
    Fine,
}

/// A line `p + t d` (d unit length).
#[derive(Debug, Clone, Copy)]
struct Line {
    p: [f64; 2],
    d: [f64; 2],
}

/// Refines four corners (OpenCV order, pixels); `None` when an edge is too faint, too
/// short or leaves the image (the caller keeps ArUco's corners).
#[must_use]
pub fn refine_corners(img: &GrayView<'_>, corners: &[[f64; 2]; 4]) -> Option<[[f64; 2]; 4]> {
    let mut current = *corners;
    // A coarse pass (ArUco's corners sit up to a pixel inside the marker), then two fine
    // ones, each sampling along the better edges of the one before.
    for mode in [Mode::Coarse, Mode::Fine, Mode::Fine] {
        let centroid = mean(&current);
        let mut lines = [Line {
            p: [0.0; 2],
            d: [0.0; 2],
        }; 4];
        for (i, line) in lines.iter_mut().enumerate() {
            *line = fit_edge(img, current[i], current[(i + 1) % 4], centroid, mode)?;
        }
        let mut next = current;
        for (i, c) in next.iter_mut().enumerate() {
            *c = intersect(lines[(i + 3) % 4], lines[i])?;
        }
        current = next;
    }
    let side = (0..4)
        .map(|i| {
            let (a, b) = (current[i], current[(i + 1) % 4]);
            (a[0] - b[0]).hypot(a[1] - b[1])
        })
        .sum::<f64>()
        / 4.0;
    let max_shift = (MAX_SHIFT_SIDES * side).max(1.0);
    let moved = corners
        .iter()
        .zip(&current)
        .all(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) <= max_shift);
    moved.then_some(current)
}

fn mean(c: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        0.25 * c.iter().map(|p| p[0]).sum::<f64>(),
        0.25 * c.iter().map(|p| p[1]).sum::<f64>(),
    ]
}

/// Edge from corner `a` to corner `b`: normals through it, the edge point on each, a line
/// through those points.
fn fit_edge(
    img: &GrayView<'_>,
    a: [f64; 2],
    b: [f64; 2],
    centroid: [f64; 2],
    mode: Mode,
) -> Option<Line> {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    if len < 4.0 {
        return None;
    }
    let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
    let mut n = [d[1], -d[0]];
    if n[0] * (mid[0] - centroid[0]) + n[1] * (mid[1] - centroid[1]) < 0.0 {
        n = [-n[0], -n[1]];
    }
    // The border and the quiet zone are one cell (a sixth of the side) wide each.
    let cell = len / 6.0;
    let half = 0.6 * cell;
    let base_at = |t: f64| [a[0] + d[0] * t, a[1] + d[1] * t];
    // Stay a cell away from the corners, where the other edge shows in the profile.
    let ts: [f64; ALONG] =
        std::array::from_fn(|k| cell + (len - 2.0 * cell) * (k as f64 + 0.5) / ALONG as f64);
    if mode == Mode::Coarse {
        // From a cell inside to 1.5 cells outside, a step at a time.
        let mut steps = vec![-cell];
        let mut s = -cell;
        while s < 1.5 * cell {
            s += COARSE_STEP_PX;
            steps.push(s);
        }
        let mut values = vec![0.0f32; steps.len()];
        let mut pts = Vec::with_capacity(ALONG);
        for &t in &ts {
            let base = base_at(t);
            img.profile(base, n, &steps, &mut values)?;
            let (mut best, mut best_s) = (0.0f32, None);
            for (k, pair) in values.windows(2).enumerate() {
                if pair[1] - pair[0] > best {
                    best = pair[1] - pair[0];
                    best_s = Some(steps[k] + 0.5 * COARSE_STEP_PX);
                }
            }
            if let Some(e) = best_s {
                pts.push([base[0] + n[0] * e, base[1] + n[1] * e]);
            }
        }
        return (pts.len() >= ALONG / 2).then(|| fit_line(&pts)).flatten();
    }
    let step = 2.0 * half / (ACROSS - 1) as f64;
    let steps: [f64; ACROSS] = std::array::from_fn(|k| -half + step * k as f64);
    let mut profiles = [[0.0f32; ACROSS]; ALONG];
    let mut blacks = [0.0f32; ALONG];
    let mut whites = [0.0f32; ALONG];
    for (k, &t) in ts.iter().enumerate() {
        let base = base_at(t);
        img.profile(base, n, &steps, &mut profiles[k])?;
        // Within the profile's ends: inside the image.
        let mut ends = [0.0f32; 2];
        img.profile(base, n, &[-0.5 * cell, 0.5 * cell], &mut ends)?;
        [blacks[k], whites[k]] = ends;
    }
    let (black, white) = (median(&mut blacks), median(&mut whites));
    let contrast = white - black;
    if contrast < MIN_CONTRAST {
        return None;
    }
    let mut pts = Vec::with_capacity(ALONG);
    for (&t, profile) in ts.iter().zip(&profiles) {
        // Trapezoid rule over [-half, half] of the normalised profile.
        let mut area = 0.0;
        for (k, &p) in profile.iter().enumerate() {
            let v = f64::from((p - black) / contrast);
            area += if k == 0 || k == ACROSS - 1 {
                0.5 * v
            } else {
                v
            };
        }
        let e = half - area * step;
        if e.abs() < half {
            let base = base_at(t);
            pts.push([base[0] + n[0] * e, base[1] + n[1] * e]);
        }
    }
    if pts.len() < ALONG / 2 {
        return None;
    }
    fit_line(&pts)
}

fn median(v: &mut [f32]) -> f32 {
    v.sort_unstable_by(f32::total_cmp);
    v[v.len() / 2]
}

/// Total least squares line through points.
fn fit_line(pts: &[[f64; 2]]) -> Option<Line> {
    let n = pts.len() as f64;
    let c = [
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    // Principal direction of the scatter matrix.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let d = [angle.cos(), angle.sin()];
    (sxx + syy > 0.0 && angle.is_finite()).then_some(Line { p: c, d })
}

fn intersect(l1: Line, l2: Line) -> Option<[f64; 2]> {
    let det = l1.d[0] * l2.d[1] - l1.d[1] * l2.d[0];
    if det.abs() < 0.2 {
        return None; // nearly parallel: not neighbouring edges of a marker
    }
    let w = [l2.p[0] - l1.p[0], l2.p[1] - l1.p[1]];
    let t = (w[0] * l2.d[1] - w[1] * l2.d[0]) / det;
    Some([l1.p[0] + t * l1.d[0], l1.p[1] + t * l1.d[1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A marker-like square (black border cell, white inside and quiet zone) drawn with
    /// exact area coverage (8x8 supersampling, in linear light, sRGB-encoded).
    fn square_image(centre: [f64; 2], side: f64, angle: f64) -> (Vec<u8>, usize, usize) {
        let (w, h) = (64usize, 64usize);
        let (s, c) = angle.sin_cos();
        let cell = side / 6.0;
        let mut img = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for sy in 0..8 {
                    for sx in 0..8 {
                        let px = x as f64 - 0.5 + (sx as f64 + 0.5) / 8.0 - centre[0];
                        let py = y as f64 - 0.5 + (sy as f64 + 0.5) / 8.0 - centre[1];
                        let (u, v) = (c * px + s * py, -s * px + c * py);
                        let m = u.abs().max(v.abs());
                        let black = m <= side / 2.0 && m > side / 2.0 - cell;
                        acc += if black { 0.0 } else { 1.0 };
                    }
                }
                let lin: f64 = acc / 64.0;
                let srgb = if lin <= 0.0031308 {
                    12.92 * lin
                } else {
                    1.055 * lin.powf(1.0 / 2.4) - 0.055
                };
                img[y * w + x] = (srgb * 255.0).round() as u8;
            }
        }
        (img, w, h)
    }

    #[test]
    fn corners_of_a_small_turned_square_to_a_few_hundredths_of_a_pixel() {
        // 8-bit sRGB and an edge ramp as wide as the fine window at this angle leave a
        // few hundredths of a pixel; ArUco's own corners are half a pixel off.
        let (centre, side, angle) = ([31.3, 30.8], 12.0, 0.4f64);
        let (img, w, h) = square_image(centre, side, angle);
        let view = GrayView {
            data: &img,
            width: w,
            height: h,
            step: w,
        };
        let (s, c) = angle.sin_cos();
        let hs = side / 2.0;
        // OpenCV order (image v down): top-left, top-right, bottom-right, bottom-left.
        let truth = [[-hs, -hs], [hs, -hs], [hs, hs], [-hs, hs]].map(|p| {
            [
                centre[0] + c * p[0] - s * p[1],
                centre[1] + s * p[0] + c * p[1],
            ]
        });
        let rough = truth.map(|p| [p[0].round(), p[1].round()]);
        let got = refine_corners(&view, &rough).unwrap();
        for (g, t) in got.iter().zip(&truth) {
            let err = (g[0] - t[0]).hypot(g[1] - t[1]);
            assert!(err < 0.06, "{g:?} vs {t:?}: {err}");
        }
    }

    #[test]
    fn a_blank_image_is_refused() {
        let img = vec![200u8; 64 * 64];
        let view = GrayView {
            data: &img,
            width: 64,
            height: 64,
            step: 64,
        };
        let c = [[20.0, 20.0], [32.0, 20.0], [32.0, 32.0], [20.0, 32.0]];
        assert!(refine_corners(&view, &c).is_none());
        // Corners running off the image are refused too.
        let off = [[-5.0, 20.0], [7.0, 20.0], [7.0, 32.0], [-5.0, 32.0]];
        assert!(refine_corners(&view, &off).is_none());
    }
}
