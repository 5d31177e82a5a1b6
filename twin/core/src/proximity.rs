//! Closest pairs of points, without an all-pairs loop.
//!
//! A sweep along x over points kept sorted between calls (insertion sort,
//! linear when robots move little per step): a pair is compared only while
//! its x gap is below the distance of interest.

use std::ops::ControlFlow;

/// Reusable state for proximity queries over a moving point set.
#[derive(Debug, Clone, Default)]
pub struct Sweep {
    order: Vec<usize>,
}

impl Sweep {
    fn sort(&mut self, points: &[[f64; 2]]) {
        if self.order.len() != points.len() {
            self.order = (0..points.len()).collect();
        }
        // Insertion sort: nearly sorted input from the previous step.
        for k in 1..self.order.len() {
            let mut j = k;
            while j > 0 && points[self.order[j - 1]][0] > points[self.order[j]][0] {
                self.order.swap(j - 1, j);
                j -= 1;
            }
        }
    }

    /// The smallest distance between two of `points`, with the pair (lower
    /// index first); `None` for fewer than two points.
    pub fn closest_pair(&mut self, points: &[[f64; 2]]) -> Option<(f64, usize, usize)> {
        self.sort(points);
        let mut best: Option<(f64, usize, usize)> = None;
        let o = &self.order;
        for a in 0..o.len() {
            for b in a + 1..o.len() {
                let (p, q) = (points[o[a]], points[o[b]]);
                let dx = q[0] - p[0];
                if best.is_some_and(|b| dx >= b.0) {
                    break;
                }
                let d = dx.hypot(q[1] - p[1]);
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, o[a].min(o[b]), o[a].max(o[b])));
                }
            }
        }
        best
    }

    /// Whether any two of `points` are within `distance` (inclusive).
    pub fn any_within(&mut self, points: &[[f64; 2]], distance: f64) -> bool {
        self.visit_within(points, distance, |_, _| ControlFlow::Break(()))
            .is_break()
    }

    /// Every pair of `points` within `distance` (inclusive), lower index
    /// first, unsorted.
    pub fn pairs_within(
        &mut self,
        points: &[[f64; 2]],
        distance: f64,
        out: &mut Vec<(usize, usize)>,
    ) {
        out.clear();
        let _ = self.visit_within(points, distance, |i, j| {
            out.push((i.min(j), i.max(j)));
            ControlFlow::<()>::Continue(())
        });
    }

    /// Calls `f` for the pairs within `distance` until it breaks.
    fn visit_within<B>(
        &mut self,
        points: &[[f64; 2]],
        distance: f64,
        mut f: impl FnMut(usize, usize) -> ControlFlow<B>,
    ) -> ControlFlow<B> {
        self.sort(points);
        let o = &self.order;
        for a in 0..o.len() {
            for b in a + 1..o.len() {
                let (p, q) = (points[o[a]], points[o[b]]);
                let dx = q[0] - p[0];
                if dx > distance {
                    break;
                }
                if dx.hypot(q[1] - p[1]) <= distance {
                    f(o[a], o[b])?;
                }
            }
        }
        ControlFlow::Continue(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(points: &[[f64; 2]]) -> Option<f64> {
        let mut best: Option<f64> = None;
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                let d = (points[i][0] - points[j][0]).hypot(points[i][1] - points[j][1]);
                best = Some(best.map_or(d, |b| b.min(d)));
            }
        }
        best
    }

    proptest! {
        #[test]
        fn sweep_equals_brute_force(pts in proptest::collection::vec((-2.0f64..2.0, -1.0f64..1.0), 0..60),
                                    moves in proptest::collection::vec((-0.3f64..0.3, -0.3f64..0.3), 60),
                                    r in 0.0f64..0.5) {
            let mut points: Vec<[f64; 2]> = pts.iter().map(|p| [p.0, p.1]).collect();
            let mut sweep = Sweep::default();
            for round in 0..2 {
                let want = brute(&points);
                let got = sweep.closest_pair(&points).map(|b| b.0);
                prop_assert_eq!(want, got);
                prop_assert_eq!(want.is_some_and(|d| d <= r), sweep.any_within(&points, r));
                let mut pairs = Vec::new();
                sweep.pairs_within(&points, r, &mut pairs);
                pairs.sort_unstable();
                let mut all = Vec::new();
                for i in 0..points.len() {
                    for j in i + 1..points.len() {
                        let d = (points[i][0] - points[j][0]).hypot(points[i][1] - points[j][1]);
                        if d <= r { all.push((i, j)); }
                    }
                }
                prop_assert_eq!(all, pairs);
                if round == 0 {
                    for (p, m) in points.iter_mut().zip(&moves) { p[0] += m.0; p[1] += m.1; }
                }
            }
        }
    }
}
