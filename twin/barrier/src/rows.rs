//! Barrier rows `a^T u <= b`, the speed set, and the pruning bound.
//!
//! Every row is scaled so that each robot's block of `a` is a unit vector (or
//! zero): `a^T u` and `b` are in m/s, and tolerances are velocities.

use crate::config::{BarrierConfig, Obstacle, Profile};
use crate::output::{ConstraintKind, Wall};

/// Violations of `h` (m^2) or of a wall margin (m) this small are rounding:
/// robots held exactly at the safety distance land a hair inside it, and
/// counting that as inside would ask for a separation speed that two
/// neighbours on opposite sides cannot both give (an infeasible QP).
const ROUNDING: f64 = 1e-12;

fn forgive_rounding(h: f64) -> f64 {
    if h < 0.0 && h > -ROUNDING { 0.0 } else { h }
}

/// A violation of at most `cfg.state_resolution_m` (a distance `D` or a
/// wall margin short by that much) counts as on the boundary: `h` (pairs
/// and obstacles at distance `r`, `h ~ 2 r delta`) or the margin becomes 0.
fn forgive_resolution(h: f64, scale: f64, cfg: &BarrierConfig) -> f64 {
    if h < 0.0 && h >= -scale * cfg.state_resolution_m {
        0.0
    } else {
        h
    }
}

/// `gamma h` (paper) or `gamma h^3` (rps) for pair and obstacle rows.
#[must_use]
pub(crate) fn pair_rate(profile: Profile, gain: f64, h_m2: f64) -> f64 {
    let h_m2 = forgive_rounding(h_m2);
    match profile {
        Profile::Paper => gain * h_m2,
        Profile::Rps => gain * h_m2 * h_m2 * h_m2,
    }
}

/// `gamma m` (paper) or `0.4 gamma m^3` (rps) for boundary rows.
#[must_use]
pub(crate) fn wall_rate(profile: Profile, gain: f64, margin_m: f64) -> f64 {
    let margin_m = forgive_rounding(margin_m);
    match profile {
        Profile::Paper => gain * margin_m,
        Profile::Rps => 0.4 * gain * margin_m * margin_m * margin_m,
    }
}

/// `r*`: for `|e| > r*`, `rate(|e|^2 - D^2) > 4 |e| s_max`, so the pair row is
/// implied by the speed bounds (see the crate docs for the derivation).
#[must_use]
pub(crate) fn prune_radius_m(profile: Profile, gain: f64, d_m: f64, s_max_mps: f64) -> f64 {
    let f = |r: f64| pair_rate(profile, gain, r * r - d_m * d_m) - 4.0 * s_max_mps * r;
    let r = match profile {
        Profile::Paper => {
            let k = 2.0 * s_max_mps / gain;
            k + (k * k + d_m * d_m).sqrt()
        }
        Profile::Rps => {
            // f(D) < 0 and f is convex on [D, inf): one root, found by bisection.
            let (mut lo, mut hi) = (d_m, 2.0 * d_m + 1.0);
            while f(hi) <= 0.0 {
                lo = hi;
                hi *= 2.0;
            }
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(mid) > 0.0 { hi = mid } else { lo = mid }
            }
            hi
        }
    };
    // Outward margin: rounding must never hide a candidate pair.
    r * (1.0 + 1e-9) + 1e-12
}

/// The speed bound as a convex polygon: the paper's box or the rps octagon
/// (faces `n_k^T u <= b_k`, `n_k` at `k pi/4`; all at `alpha cos(pi/8)`
/// unless given one by one, as rps V2's single-integrator certificate
/// without walls has its first face at `alpha`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SpeedSet {
    rows: [([f64; 2], f64); 8],
    len: usize,
    /// Corners of the polygon, in order around it.
    vertices: [[f64; 2]; 8],
}

impl SpeedSet {
    pub(crate) fn new(profile: Profile, alpha_mps: f64) -> Self {
        match profile {
            Profile::Paper => {
                let a = alpha_mps;
                let mut rows = [([0.0; 2], 0.0); 8];
                rows[..4].copy_from_slice(&[
                    ([1.0, 0.0], a),
                    ([-1.0, 0.0], a),
                    ([0.0, 1.0], a),
                    ([0.0, -1.0], a),
                ]);
                let mut vertices = [[0.0; 2]; 8];
                vertices[..4].copy_from_slice(&[[a, a], [-a, a], [-a, -a], [a, -a]]);
                Self {
                    rows,
                    len: 4,
                    vertices,
                }
            }
            Profile::Rps => Self::octagon([alpha_mps * (std::f64::consts::PI / 8.0).cos(); 8]),
        }
    }

    /// The octagon with face `k` (normal at `k pi/4`) at `faces_mps[k]`
    /// (each positive).
    pub(crate) fn octagon(faces_mps: [f64; 8]) -> Self {
        let mut rows = [([0.0; 2], 0.0); 8];
        for (k, row) in rows.iter_mut().enumerate() {
            let (s, c) = (k as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
            *row = ([c, s], faces_mps[k]);
        }
        // Corner k joins faces k and k + 1.
        let mut vertices = [[0.0; 2]; 8];
        for (k, v) in vertices.iter_mut().enumerate() {
            let (n1, b1) = rows[k];
            let (n2, b2) = rows[(k + 1) % 8];
            let det = n1[0] * n2[1] - n1[1] * n2[0];
            *v = [
                (b1 * n2[1] - b2 * n1[1]) / det,
                (n1[0] * b2 - n2[0] * b1) / det,
            ];
        }
        Self {
            rows,
            len: 8,
            vertices,
        }
    }

    /// Rows `n^T u <= b` (unit normals).
    pub(crate) fn rows(&self) -> &[([f64; 2], f64)] {
        &self.rows[..self.len]
    }
    /// Largest `|u|_2` in the set.
    pub(crate) fn max_norm_mps(&self) -> f64 {
        self.vertices[..self.len]
            .iter()
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0, f64::max)
    }
    /// Support function `max_{u in set} a^T u` (attained at a vertex).
    pub(crate) fn support(&self, a: [f64; 2]) -> f64 {
        self.vertices[..self.len]
            .iter()
            .map(|v| a[0] * v[0] + a[1] * v[1])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// One row `a_i^T u_i + a_j^T u_j <= b` (`j` absent for single-robot rows).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Row {
    pub kind: ConstraintKind,
    pub i: usize,
    pub a_i: [f64; 2],
    pub j: Option<usize>,
    pub a_j: [f64; 2],
    pub b: f64,
}

impl Row {
    /// `a^T u - b` at `u` (positive: violated), in m/s.
    pub(crate) fn excess(&self, u: &[[f64; 2]]) -> f64 {
        let mut lhs = dot(self.a_i, u[self.i]);
        if let Some(j) = self.j {
            lhs += dot(self.a_j, u[j]);
        }
        lhs - self.b
    }
    /// Implied by the speed bounds alone: dropping it cannot change the QP.
    pub(crate) fn redundant(&self, speed: &SpeedSet) -> bool {
        let mut sup = speed.support(self.a_i);
        if self.j.is_some() {
            sup += speed.support(self.a_j);
        }
        self.b > sup * (1.0 + 1e-9) + 1e-15
    }
    /// `|a|^2` over both blocks.
    pub(crate) fn norm2(&self) -> f64 {
        let mut n = dot(self.a_i, self.a_i);
        if self.j.is_some() {
            n += dot(self.a_j, self.a_j);
        }
        n
    }
    /// A zero row `0 <= b`.
    pub(crate) fn is_zero(&self) -> bool {
        self.a_i == [0.0; 2] && (self.j.is_none() || self.a_j == [0.0; 2])
    }
}

#[must_use]
pub(crate) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Unit vector and length of `e`; zero vector for `e = 0`.
fn unit(e: [f64; 2]) -> ([f64; 2], f64) {
    let n = e[0].hypot(e[1]);
    if n > 0.0 {
        ([e[0] / n, e[1] / n], n)
    } else {
        ([0.0; 2], 0.0)
    }
}

/// The pair row `-2 e^T u_i + 2 e^T u_j <= rate(h)`, `e = p_i - p_j`, scaled
/// by `1 / (2 |e|)`. Also returns `h` (below `-1e-12`: already inside `D`).
pub(crate) fn pair_row(cfg: &BarrierConfig, i: usize, j: usize, p: &[[f64; 2]]) -> (Row, f64) {
    let e = [p[i][0] - p[j][0], p[i][1] - p[j][1]];
    let (n, dist) = unit(e);
    let d = cfg.si_safety_distance_m;
    let h = forgive_resolution(dist * dist - d * d, 2.0 * d, cfg);
    let rate = pair_rate(cfg.profile, cfg.gain, h);
    let h = forgive_rounding(h);
    // For e = 0 keep the sign of the rate: a zero row with b < 0 is infeasible.
    let b = if dist > 0.0 {
        rate / (2.0 * dist)
    } else {
        rate
    };
    let row = Row {
        kind: ConstraintKind::Pair { i, j },
        i,
        a_i: [-n[0], -n[1]],
        j: Some(j),
        a_j: n,
        b,
    };
    (row, h)
}

/// The four wall rows of robot `i` at `p_i` (nothing without a boundary).
/// Returns how many walls are already closer than `D/2`.
pub(crate) fn wall_rows(cfg: &BarrierConfig, i: usize, p_i: [f64; 2], out: &mut Vec<Row>) -> usize {
    let Some(bd) = cfg.boundary else { return 0 };
    let mut violated = 0;
    let half = 0.5 * cfg.si_safety_distance_m;
    for (wall, a_i, margin) in [
        (Wall::XMax, [1.0, 0.0], bd.x_max_m - half - p_i[0]),
        (Wall::XMin, [-1.0, 0.0], p_i[0] - bd.x_min_m - half),
        (Wall::YMax, [0.0, 1.0], bd.y_max_m - half - p_i[1]),
        (Wall::YMin, [0.0, -1.0], p_i[1] - bd.y_min_m - half),
    ] {
        let margin = forgive_resolution(margin, 1.0, cfg);
        violated += usize::from(forgive_rounding(margin) < 0.0);
        out.push(Row {
            kind: ConstraintKind::Boundary { robot: i, wall },
            i,
            a_i,
            j: None,
            a_j: [0.0; 2],
            b: wall_rate(cfg.profile, cfg.gain, margin),
        });
    }
    violated
}

/// One row per static obstacle: `-2 (p_i - c)^T u_i <= rate(|p_i - c|^2 - r^2)`
/// with `c` the obstacle's closest point, scaled by `1 / (2 |p_i - c|)`.
/// Returns how many obstacles are already within their clearance.
pub(crate) fn obstacle_rows(
    cfg: &BarrierConfig,
    i: usize,
    p_i: [f64; 2],
    out: &mut Vec<Row>,
) -> usize {
    let clearance = cfg.obstacle_clearance_m();
    let mut violated = 0;
    for (k, o) in cfg.obstacles.iter().enumerate() {
        let (c, r) = match *o {
            Obstacle::Point { centre_m, radius_m } => (centre_m, clearance + radius_m),
            Obstacle::Segment {
                start_m: a,
                end_m: b,
            } => {
                let ab = [b[0] - a[0], b[1] - a[1]];
                let len2 = dot(ab, ab);
                let t = if len2 > 0.0 {
                    (dot([p_i[0] - a[0], p_i[1] - a[1]], ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                ([a[0] + t * ab[0], a[1] + t * ab[1]], clearance)
            }
        };
        let (n, dist) = unit([p_i[0] - c[0], p_i[1] - c[1]]);
        let h = forgive_resolution(dist * dist - r * r, 2.0 * r, cfg);
        violated += usize::from(forgive_rounding(h) < 0.0);
        let rate = pair_rate(cfg.profile, cfg.gain, h);
        out.push(Row {
            kind: ConstraintKind::Obstacle {
                robot: i,
                obstacle: k,
            },
            i,
            a_i: [-n[0], -n[1]],
            j: None,
            a_j: [0.0; 2],
            b: if dist > 0.0 {
                rate / (2.0 * dist)
            } else {
                rate
            },
        });
    }
    violated
}

/// Per-robot rows that are never pruned: the speed polygon and, for
/// unicycles with drive limits, `+-v +- (l/2) omega <= w` written in `u`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LimitRows {
    rows: [([f64; 2], f64, bool); 12],
    len: usize,
}

impl LimitRows {
    pub(crate) fn new(cfg: &BarrierConfig, theta_rad: f64) -> Self {
        let mut rows = [([0.0; 2], 0.0, false); 12];
        let mut len = 0;
        for &(a, b) in cfg.speed_set.rows() {
            rows[len] = (a, b, false);
            len += 1;
        }
        if let Some(dl) = cfg.drive_limits {
            // v = c^T u, omega = n^T u / d with c = heading, n = its left normal.
            let (s, c) = theta_rad.sin_cos();
            let k = dl.base_length_m / (2.0 * cfg.projection_distance_m());
            // With a gap, v = m_v^T u and omega = m_w^T u (see `motion`).
            let ideal = cfg.gap == [1.0; 3];
            let (mv, mw) = cfg.motion().inverse_rows(theta_rad);
            let half = 0.5 * dl.base_length_m;
            for (sv, sw) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let a = if ideal {
                    [sv * c - sw * k * s, sv * s + sw * k * c]
                } else {
                    [
                        sv * mv[0] + sw * half * mw[0],
                        sv * mv[1] + sw * half * mw[1],
                    ]
                };
                let (n, norm) = unit(a);
                rows[len] = (n, dl.wheel_speed_limit_mps / norm, true);
                len += 1;
            }
        }
        Self { rows, len }
    }
    /// `(normal, bound, is_drive_row)`.
    pub(crate) fn rows(&self) -> &[([f64; 2], f64, bool)] {
        &self.rows[..self.len]
    }
    /// Only the rows whose bit is set in `mask`.
    pub(crate) fn masked(&self, mask: u16) -> Self {
        let mut out = Self {
            rows: self.rows,
            len: 0,
        };
        for k in 0..self.len {
            if mask & (1 << k) != 0 {
                out.rows[out.len] = self.rows[k];
                out.len += 1;
            }
        }
        out
    }
    pub(crate) fn hold(&self, u: [f64; 2]) -> bool {
        self.rows().iter().all(|&(a, b, _)| dot(a, u) <= b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::BarrierConfig;

    #[test]
    fn paper_prune_radius_is_the_root_of_the_bound() {
        let (g, d, s) = (10.0, 0.08, 0.1 * std::f64::consts::SQRT_2);
        let r = prune_radius_m(Profile::Paper, g, d, s);
        // gamma (r^2 - D^2) = 4 s r at the root.
        assert!((g * (r * r - d * d) - 4.0 * s * r).abs() < 1e-9);
        let rr = prune_radius_m(Profile::Rps, 100.0, 0.15, 0.2);
        assert!(
            (100.0 * (rr * rr - 0.0225).powi(3) - 0.8 * rr).abs() < 1e-7,
            "{rr}"
        );
        assert!(rr > 0.41 && rr < 0.42, "{rr}");
    }

    #[test]
    fn octagon_matches_rps_v2() {
        let s = SpeedSet::new(Profile::Rps, 0.2);
        assert_eq!(s.rows().len(), 8);
        let face = 0.2 * (std::f64::consts::PI / 8.0).cos();
        assert!(s.rows().iter().all(|r| (r.1 - face).abs() < 1e-15));
        // Vertices on the circle of radius alpha, faces at alpha cos(pi/8).
        assert!((s.support([1.0, 0.0]) - face).abs() < 1e-15);
        assert!((s.max_norm_mps() - 0.2).abs() < 1e-15);
        let b = SpeedSet::new(Profile::Paper, 0.1);
        assert!((b.support([0.6, -0.8]) - 0.14).abs() < 1e-15);
    }

    /// rps V2's single-integrator certificate without walls puts its first
    /// face at `alpha` and the rest at `alpha cos(pi/8)`: the corners next
    /// to it move out to `(alpha, +-(sqrt(2) alpha cos(pi/8) - alpha))`.
    #[test]
    fn octagon_with_a_wider_first_face() {
        let c = 0.2 * (std::f64::consts::PI / 8.0).cos();
        let s = SpeedSet::octagon([0.2, c, c, c, c, c, c, c]);
        let y = std::f64::consts::SQRT_2 * c - 0.2;
        assert!((s.support([1.0, 0.0]) - 0.2).abs() < 1e-15);
        assert!((s.support([0.0, 1.0]) - c).abs() < 1e-15);
        assert!((s.support([0.0, -1.0]) - c).abs() < 1e-15);
        assert!((s.max_norm_mps() - 0.2f64.hypot(y)).abs() < 1e-15);
        // The box's corners.
        let b = SpeedSet::new(Profile::Paper, 0.1);
        assert!((b.max_norm_mps() - 0.1 * std::f64::consts::SQRT_2).abs() < 1e-15);
    }

    #[test]
    fn hand_computed_pair_and_wall_rows() {
        let cfg = BarrierConfig::builder(Profile::Paper)
            .boundary(crate::Boundary::from_array([-1.0, 1.0, -1.0, 1.0]))
            .build()
            .unwrap();
        let p = [[0.0, 0.0], [0.2, 0.0]];
        let (row, h) = pair_row(&cfg, 0, 1, &p);
        // e = (-0.2, 0): -2 e^T u_0 = 0.4 u_0x <= 10 (0.04 - 0.0064), scaled by 1/0.4.
        assert!((h - 0.0336).abs() < 1e-15);
        assert_eq!((row.a_i, row.a_j), ([1.0, 0.0], [-1.0, 0.0]));
        assert!((row.b - 0.84).abs() < 1e-12);
        let mut rows = Vec::new();
        wall_rows(&cfg, 0, [0.5, 0.0], &mut rows);
        // u_x <= 10 (1 - 0.04 - 0.5)
        assert!((rows[0].b - 4.6).abs() < 1e-12 && rows[0].a_i == [1.0, 0.0]);
    }
}
