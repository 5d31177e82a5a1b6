//! [`TrailRecorder`]: fills each robot's `trail_m` from the poses of earlier frames, for
//! callers whose log stores poses only.

use std::collections::BTreeMap;

use crate::scene::FrameState;

/// Keeps the last `max_points` positions of every robot, at least `min_spacing_m` apart.
#[derive(Debug, Clone)]
pub struct TrailRecorder {
    pub max_points: usize,
    pub min_spacing_m: f64,
    history: BTreeMap<u32, Vec<[f64; 2]>>,
}

impl TrailRecorder {
    #[must_use]
    pub fn new(max_points: usize, min_spacing_m: f64) -> TrailRecorder {
        TrailRecorder {
            max_points,
            min_spacing_m,
            history: BTreeMap::new(),
        }
    }

    /// Sets every robot's `trail_m` to its history (oldest first), then records its pose.
    /// Non-finite poses are not recorded.
    pub fn record(&mut self, frame: &mut FrameState) {
        for r in &mut frame.robots {
            let h = self.history.entry(r.id).or_default();
            r.trail_m.clone_from(h);
            if !r.pose.is_finite() {
                continue;
            }
            let p = [r.pose.x_m, r.pose.y_m];
            let far = h
                .last()
                .is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= self.min_spacing_m);
            if far {
                h.push(p);
                if h.len() > self.max_points {
                    let extra = h.len() - self.max_points;
                    h.drain(..extra);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Pose2, RobotState};

    #[test]
    fn keeps_spaced_bounded_history() {
        let mut rec = TrailRecorder::new(3, 0.05);
        let mut last = FrameState::default();
        for k in 0..10 {
            let x = f64::from(k) * 0.03;
            let mut f = FrameState {
                time_s: f64::from(k),
                robots: vec![RobotState::new(4, Pose2::new(x, 0.0, 0.0))],
            };
            rec.record(&mut f);
            last = f;
        }
        let t = &last.robots[0].trail_m;
        assert_eq!(t.len(), 3);
        assert!(t.windows(2).all(|w| w[1][0] - w[0][0] >= 0.05 - 1e-12));
        assert!(t.last().unwrap()[0] < 0.27);
    }
}
