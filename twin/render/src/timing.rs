//! Which logged state each video frame shows.
//!
//! A log of N steps of `step_s` covers `N * step_s` seconds; a video of it at `fps` has
//! `round(N * step_s * fps)` frames, frame k shows the latest state at or before
//! `t_0 + k / fps` (sample and hold), so the video lasts as long as the run.

/// Frame count of a video of `duration_s` at `fps` (0 for an empty or invalid input).
#[must_use]
pub fn frame_count(duration_s: f64, fps: f64) -> u64 {
    if !(duration_s.is_finite() && fps.is_finite() && duration_s > 0.0 && fps > 0.0) {
        return 0;
    }
    (duration_s * fps).round() as u64
}

/// For states at `times_s` (sorted ascending), each `step_s` long, the index of the state
/// each video frame at `fps` shows. Empty when there are no states or inputs are invalid.
#[must_use]
pub fn frame_schedule(times_s: &[f64], step_s: f64, fps: f64) -> Vec<usize> {
    let (Some(&t0), Some(&t_last)) = (times_s.first(), times_s.last()) else {
        return Vec::new();
    };
    if !(step_s.is_finite() && step_s > 0.0)
        || times_s
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]).is_none_or(|o| o.is_lt()))
    {
        return Vec::new();
    }
    let n = frame_count(t_last - t0 + step_s, fps);
    let mut out = Vec::with_capacity(n as usize);
    let mut i = 0usize;
    for k in 0..n {
        // A small tolerance so that state k * step_s is shown at frame time k / fps.
        let t = t0 + k as f64 / fps + 1e-9 * step_s.max(1.0);
        while i + 1 < times_s.len() && times_s[i + 1] <= t {
            i += 1;
        }
        out.push(i);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_hertz_log_at_thirty_and_fifteen_fps() {
        let times: Vec<f64> = (0..90).map(|k| f64::from(k) / 30.0).collect();
        let at30 = frame_schedule(&times, 1.0 / 30.0, 30.0);
        assert_eq!(at30, (0..90).collect::<Vec<_>>());
        let at15 = frame_schedule(&times, 1.0 / 30.0, 15.0);
        assert_eq!(at15.len(), 45);
        assert_eq!(at15[..4], [0, 2, 4, 6]);
        let at60 = frame_schedule(&times, 1.0 / 30.0, 60.0);
        assert_eq!(at60.len(), 180);
        assert_eq!(at60[..4], [0, 0, 1, 1]);
    }

    #[test]
    fn rps_step_and_bad_input() {
        let times: Vec<f64> = (0..100).map(|k| f64::from(k) * 0.033).collect();
        assert_eq!(frame_schedule(&times, 0.033, 30.0).len(), 99);
        assert!(frame_schedule(&[], 0.033, 30.0).is_empty());
        assert!(frame_schedule(&[1.0, 0.0], 0.033, 30.0).is_empty());
        assert_eq!(frame_count(f64::NAN, 30.0), 0);
    }
}
