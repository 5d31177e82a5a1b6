//! Fault-tolerant rendezvous: the resilient "safe point" of Park and
//! Hutchinson ("Fault-tolerant rendezvous of multirobot systems", IEEE
//! T-RO 2017).
//!
//! A robot sees the positions `P` of itself and its neighbours, of which up
//! to `F` may belong to faulty or malicious robots that move arbitrarily.
//! Every subset of `P` with `|P| - F` points leaves out at most `F` of them,
//! so one such subset holds only cooperating robots; the intersection
//!
//! ```text
//! S = intersection over S' in P, |S'| = |P| - F, of conv(S')
//! ```
//!
//! therefore lies in the convex hull of the cooperating robots' positions,
//! whatever the faulty ones do. By Helly's theorem `S` is not empty in the
//! plane when `|P| >= 3 F + 1`. Each cooperating robot moving towards a
//! point of `S` (here its centroid) keeps the cooperating robots inside
//! their shrinking hull, and they gather.

/// The centroid of the resilient safe set `S` of `points` (the robot's own
/// position and its neighbours') with up to `max_faulty` faulty points;
/// `None` when `S` is empty or degenerate (fewer than `3 F + 1` points, or
/// points on a line), in which case staying put is safe.
#[must_use]
pub fn safe_point(points: &[[f64; 2]], max_faulty: usize) -> Option<[f64; 2]> {
    let m = points.len();
    if m == 0 || m < 3 * max_faulty + 1 {
        return None;
    }
    if max_faulty == 0 {
        return polygon_centroid(&convex_hull(points));
    }
    let mut region: Option<Vec<[f64; 2]>> = None;
    let mut left_out = (0..max_faulty).collect::<Vec<usize>>();
    loop {
        let kept: Vec<[f64; 2]> = (0..m)
            .filter(|k| !left_out.contains(k))
            .map(|k| points[k])
            .collect();
        let hull = convex_hull(&kept);
        if hull.len() < 3 {
            return None;
        }
        let next = match region {
            None => hull,
            Some(r) => clip(&r, &hull),
        };
        if next.len() < 3 {
            return None;
        }
        region = Some(next);
        if !next_combination(&mut left_out, m) {
            break;
        }
    }
    polygon_centroid(&region?)
}

/// Advances `c` (sorted, distinct indices in `0..m`) to the next
/// combination in lexicographic order; false after the last.
fn next_combination(c: &mut [usize], m: usize) -> bool {
    let k = c.len();
    for i in (0..k).rev() {
        if c[i] < m - k + i {
            c[i] += 1;
            for j in i + 1..k {
                c[j] = c[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The convex hull of `points`, counter-clockwise, without collinear
/// vertices (Andrew's monotone chain); fewer than 3 vertices when the
/// points are on a line.
#[must_use]
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The part of the convex polygon `subject` inside the convex polygon
/// `clip_ccw` (both counter-clockwise; Sutherland-Hodgman).
#[must_use]
pub fn clip(subject: &[[f64; 2]], clip_ccw: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = subject.to_vec();
    for (k, &a) in clip_ccw.iter().enumerate() {
        let b = clip_ccw[(k + 1) % clip_ccw.len()];
        let input = std::mem::take(&mut out);
        for (i, &p) in input.iter().enumerate() {
            let q = input[(i + 1) % input.len()];
            let (sp, sq) = (cross(a, b, p), cross(a, b, q));
            if sp >= 0.0 {
                out.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
        if out.is_empty() {
            break;
        }
    }
    out
}

/// The area centroid of a simple polygon; the mean of its vertices when
/// its area is (numerically) zero; `None` for no vertices.
#[must_use]
pub fn polygon_centroid(polygon: &[[f64; 2]]) -> Option<[f64; 2]> {
    let n = polygon.len();
    if n == 0 {
        return None;
    }
    let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for (i, p) in polygon.iter().enumerate() {
        let q = polygon[(i + 1) % n];
        let w = p[0] * q[1] - q[0] * p[1];
        a2 += w;
        cx += (p[0] + q[0]) * w;
        cy += (p[1] + q[1]) * w;
    }
    if a2.abs() < 1e-14 {
        let k = 1.0 / n as f64;
        let s = polygon
            .iter()
            .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
        return Some([s[0] * k, s[1] * k]);
    }
    Some([cx / (3.0 * a2), cy / (3.0 * a2)])
}

/// Whether `p` lies in the convex polygon `hull_ccw`, up to `tol_m`.
#[must_use]
pub fn in_convex_polygon(p: [f64; 2], hull_ccw: &[[f64; 2]], tol_m: f64) -> bool {
    let n = hull_ccw.len();
    (0..n).all(|k| {
        let (a, b) = (hull_ccw[k], hull_ccw[(k + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        len == 0.0 || cross(a, b, p) / len >= -tol_m
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_clip_and_centroid_by_hand() {
        let sq = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.5, 0.0],
        ];
        let h = convex_hull(&sq);
        assert_eq!(h, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert_eq!(polygon_centroid(&h), Some([0.5, 0.5]));
        // The unit square clipped by the square shifted by (0.5, 0.5):
        // the quarter [0.5, 1]^2, centroid (0.75, 0.75).
        let shifted: Vec<[f64; 2]> = h.iter().map(|p| [p[0] + 0.5, p[1] + 0.5]).collect();
        let c = polygon_centroid(&clip(&h, &shifted)).unwrap();
        assert!(
            (c[0] - 0.75).abs() < 1e-12 && (c[1] - 0.75).abs() < 1e-12,
            "{c:?}"
        );
        assert!(in_convex_polygon([0.5, 0.2], &h, 0.0));
        assert!(!in_convex_polygon([1.2, 0.2], &h, 0.1));
        assert!(convex_hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).len() < 3);
    }

    #[test]
    fn safe_point_ignores_one_outlier() {
        // Four corners of the unit square and an outlier far away, F = 1.
        let mut p = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [50.0, -30.0],
        ];
        let s = safe_point(&p, 1).unwrap();
        let square = convex_hull(&p[..4]);
        assert!(in_convex_polygon(s, &square, 1e-9), "{s:?}");
        // Wherever the outlier is, the safe point stays in the square.
        for k in 0..50 {
            let a = k as f64 * 0.7;
            p[4] = [0.5 + 3.0 * a.cos(), 0.5 + 3.0 * a.sin()];
            let s = safe_point(&p, 1).unwrap();
            assert!(in_convex_polygon(s, &square, 1e-9), "{k}: {s:?}");
        }
    }

    #[test]
    fn safe_point_of_a_regular_pentagon_is_its_centre() {
        // Leaving out one vertex at a time leaves the inner pentagon of the
        // pentagram, centred on the centre.
        let p: Vec<[f64; 2]> = (0..5)
            .map(|k| {
                let a = 0.3 + k as f64 * 2.0 * std::f64::consts::PI / 5.0;
                [1.0 + a.cos(), -2.0 + a.sin()]
            })
            .collect();
        let s = safe_point(&p, 1).unwrap();
        assert!(
            (s[0] - 1.0).abs() < 1e-12 && (s[1] + 2.0).abs() < 1e-12,
            "{s:?}"
        );
    }

    #[test]
    fn too_few_points_or_collinear_give_none() {
        assert_eq!(safe_point(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], 1), None);
        let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert_eq!(safe_point(&line, 1), None);
        assert_eq!(safe_point(&[[0.3, 0.2]], 0), Some([0.3, 0.2]));
    }

    #[test]
    fn combinations_enumerate() {
        let mut c = vec![0, 1];
        let mut n = 1;
        while next_combination(&mut c, 4) {
            n += 1;
        }
        assert_eq!(n, 6);
    }
}
