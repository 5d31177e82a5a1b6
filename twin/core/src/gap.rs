//! The simulation-to-hardware gap: identifying it from a log, and measuring
//! how far two runs of the same experiment are apart.
//!
//! **Calibration** (the paper's system identification). The observed rates
//! are modelled as `alpha_i` times the unicycle model's:
//!
//! ```text
//! x_hat' = alpha_1 v cos(theta),  y_hat' = alpha_2 v sin(theta),  theta_hat' = alpha_3 omega
//! ```
//!
//! With the observed rates Euler-differenced from consecutive observed poses
//! and the model's rates from the commands and observed headings, each
//! `alpha_i` is the least-squares solution `(X^T X)^-1 X^T X_hat` of its own
//! one-column regression; the residuals are what the model leaves
//! unexplained.
//!
//! **Trajectory error** (the paper's `E`): the mean over the time samples of
//! one run of the distance from its position to the closest point of the
//! other run's path, `E = (1/T) integral_0^T min_tau |x_a(tau) - x_b(t)| dt`.

use serde::Serialize;
use twin_control::wrap_angle;

/// One sample of a calibration log: at `time_s` the robot was observed at
/// `pose` and executed `command`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSample {
    pub time_s: f64,
    /// Observed pose `[x_m, y_m, theta_rad]`.
    pub pose: [f64; 3],
    /// Executed command `[v_mps, omega_radps]`.
    pub command: [f64; 2],
}

/// Identified gap coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Calibration {
    /// `alpha_1..3`.
    pub alpha: [f64; 3],
    /// Root-mean-square residual of each regression (m/s, m/s, rad/s).
    pub residual_rms: [f64; 3],
    /// Standard error of each coefficient.
    pub alpha_std_error: [f64; 3],
    /// Samples (rate pairs) used.
    pub samples: usize,
    /// The same coefficients by instrumental variables: each rate pair's
    /// model rates instrumented by the previous pair's, `sum z y / sum z x`.
    /// Consistent for closed-loop data, where plain least squares is not:
    /// a controller computes the command of step `k` from the observation
    /// at `k`, whose noise also enters the Euler-differenced rate, so
    /// regressor and error correlate (with the default camera noise,
    /// least squares overestimates `alpha_3` by about 2 % on the waypoint
    /// track). `None` when the instruments carry no signal.
    pub alpha_iv: Option<[f64; 3]>,
    /// Standard error of each instrumental-variables coefficient.
    pub alpha_iv_std_error: Option<[f64; 3]>,
    /// Rate pairs with an instrument (a previous pair in the same track).
    pub iv_samples: usize,
}

/// Why calibration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("need at least 3 samples of one robot, got {0}")]
    TooFewSamples(usize),
    #[error(
        "the commands never excite {0} (all its model rates are zero): drive and turn the robot"
    )]
    NotExcited(&'static str),
}

/// Least-squares gap coefficients from consecutive samples of one robot.
/// Pairs with a non-positive time step are skipped.
pub fn calibrate(samples: &[CalibrationSample]) -> Result<Calibration, CalibrationError> {
    calibrate_tracks(&[samples])
}

/// Least-squares gap coefficients pooled over several tracks (one per robot,
/// or several stretches of one robot): rate pairs are formed only between
/// consecutive samples of the same track, and every pair of every track
/// enters the same three regressions. Pairs with a non-positive time step
/// are skipped.
pub fn calibrate_tracks(tracks: &[&[CalibrationSample]]) -> Result<Calibration, CalibrationError> {
    let total: usize = tracks.iter().map(|t| t.len()).sum();
    if total < 3 {
        return Err(CalibrationError::TooFewSamples(total));
    }
    // Sums for the three one-column regressions.
    let mut xx = [0.0f64; 3];
    let mut xy = [0.0f64; 3];
    let mut yy = [0.0f64; 3];
    let mut n = 0usize;
    // Instrumental variables: sums of z x, z y, z z and of the plain
    // regression's terms over the pairs that have an instrument.
    let (mut zx, mut zy, mut zz) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    let (mut ixx, mut ixy, mut iyy) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    let mut n_iv = 0usize;
    // The previous pair's model rates, within the same track.
    let mut previous: Option<[f64; 3]> = None;
    let pairs = tracks.iter().flat_map(|t| {
        t.windows(2)
            .enumerate()
            .map(|(k, w)| (k == 0, &w[0], &w[1]))
    });
    for (first_of_track, a, b) in pairs {
        if first_of_track {
            previous = None;
        }
        let dt = b.time_s - a.time_s;
        // Not after `a` (or not a number): no rate to compare.
        if dt.is_nan() || dt <= 0.0 {
            previous = None;
            continue;
        }
        let (s, c) = a.pose[2].sin_cos();
        let model = [a.command[0] * c, a.command[0] * s, a.command[1]];
        let observed = [
            (b.pose[0] - a.pose[0]) / dt,
            (b.pose[1] - a.pose[1]) / dt,
            wrap_angle(b.pose[2] - a.pose[2]) / dt,
        ];
        for i in 0..3 {
            xx[i] += model[i] * model[i];
            xy[i] += model[i] * observed[i];
            yy[i] += observed[i] * observed[i];
        }
        n += 1;
        if let Some(z) = previous {
            for i in 0..3 {
                zx[i] += z[i] * model[i];
                zy[i] += z[i] * observed[i];
                zz[i] += z[i] * z[i];
                ixx[i] += model[i] * model[i];
                ixy[i] += model[i] * observed[i];
                iyy[i] += observed[i] * observed[i];
            }
            n_iv += 1;
        }
        previous = Some(model);
    }
    if n < 2 {
        return Err(CalibrationError::TooFewSamples(n));
    }
    let names = ["x (v cos theta)", "y (v sin theta)", "theta (omega)"];
    let mut alpha = [0.0; 3];
    let mut residual_rms = [0.0; 3];
    let mut alpha_std_error = [0.0; 3];
    for i in 0..3 {
        if xx[i] <= 0.0 {
            return Err(CalibrationError::NotExcited(names[i]));
        }
        alpha[i] = xy[i] / xx[i];
        // Residual sum of squares of y - alpha x, from the sums.
        let rss = (yy[i] - 2.0 * alpha[i] * xy[i] + alpha[i] * alpha[i] * xx[i]).max(0.0);
        residual_rms[i] = (rss / n as f64).sqrt();
        alpha_std_error[i] = (rss / (n as f64 - 1.0) / xx[i]).sqrt();
    }
    // IV: alpha = sum z y / sum z x; its variance sigma^2 sum z^2 / (sum z x)^2.
    let iv_excited = n_iv >= 2 && (0..3).all(|i| zx[i].abs() > 1e-12 * zz[i].max(1e-300));
    let (alpha_iv, alpha_iv_std_error) = if iv_excited {
        let mut a = [0.0; 3];
        let mut e = [0.0; 3];
        for i in 0..3 {
            a[i] = zy[i] / zx[i];
            let rss = (iyy[i] - 2.0 * a[i] * ixy[i] + a[i] * a[i] * ixx[i]).max(0.0);
            let sigma2 = rss / (n_iv as f64 - 1.0);
            e[i] = (sigma2 * zz[i]).sqrt() / zx[i].abs();
        }
        (Some(a), Some(e))
    } else {
        (None, None)
    };
    Ok(Calibration {
        alpha,
        residual_rms,
        alpha_std_error,
        samples: n,
        alpha_iv,
        alpha_iv_std_error,
        iv_samples: n_iv,
    })
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * ab[0]).hypot(p[1] - a[1] - t * ab[1])
}

/// The trajectory error `E` (m) of path `b` against path `a`: the mean over
/// `b`'s (uniformly timed) samples of the distance to the closest point of
/// the polyline through `a`. `None` if either path is empty.
#[must_use]
pub fn trajectory_error_m(a: &[[f64; 2]], b: &[[f64; 2]]) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let closest = |p: [f64; 2]| -> f64 {
        if a.len() == 1 {
            return (p[0] - a[0][0]).hypot(p[1] - a[0][1]);
        }
        a.windows(2)
            .map(|s| segment_distance(p, s[0], s[1]))
            .fold(f64::INFINITY, f64::min)
    };
    Some(b.iter().map(|p| closest(*p)).sum::<f64>() / b.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::{Stream, gaussian, stream};

    /// A robot driven along a wandering path with the given gap, observed
    /// with noise.
    fn synthetic(alpha: [f64; 3], n: usize, obs_std: [f64; 3]) -> Vec<CalibrationSample> {
        let dt = 1.0 / 30.0;
        let mut rng = stream(1, Stream::Observation);
        let mut p = [0.0f64, 0.0, 0.3];
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let command = [0.15 + 0.05 * (0.3 * t).sin(), 1.5 * (0.7 * t).sin()];
                let obs = [
                    p[0] + gaussian(&mut rng, obs_std[0]),
                    p[1] + gaussian(&mut rng, obs_std[1]),
                    p[2] + gaussian(&mut rng, obs_std[2]),
                ];
                let s = CalibrationSample {
                    time_s: t,
                    pose: obs,
                    command,
                };
                p[0] += dt * alpha[0] * command[0] * p[2].cos();
                p[1] += dt * alpha[1] * command[0] * p[2].sin();
                p[2] += dt * alpha[2] * command[1];
                s
            })
            .collect()
    }

    /// A robot steering towards a heading reference from its own noisy
    /// observations (closed loop, as every controller does).
    fn closed_loop(alpha: [f64; 3], n: usize, obs_std: [f64; 3]) -> Vec<CalibrationSample> {
        let dt = 1.0 / 30.0;
        let mut rng = stream(2, Stream::Observation);
        let mut p = [0.0f64, 0.0, 0.3];
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let obs = [
                    p[0] + gaussian(&mut rng, obs_std[0]),
                    p[1] + gaussian(&mut rng, obs_std[1]),
                    p[2] + gaussian(&mut rng, obs_std[2]),
                ];
                let reference = 2.0 * (0.05 * t).sin();
                let command = [0.12, 4.0 * wrap_angle(reference - obs[2])];
                p[0] += dt * alpha[0] * command[0] * p[2].cos();
                p[1] += dt * alpha[1] * command[0] * p[2].sin();
                p[2] += dt * alpha[2] * command[1];
                CalibrationSample {
                    time_s: t,
                    pose: obs,
                    command,
                }
            })
            .collect()
    }

    #[test]
    fn instruments_remove_the_closed_loop_bias() {
        let want = [0.8645, 0.8119, 0.4640];
        let c = calibrate(&closed_loop(want, 30_000, [0.002, 0.002, 0.01])).unwrap();
        let iv = c.alpha_iv.unwrap();
        for i in 0..3 {
            assert!(
                (iv[i] / want[i] - 1.0).abs() < 0.01,
                "IV {iv:?} vs {want:?}"
            );
        }
        // Plain least squares is off on alpha_3 by far more than its error.
        assert!(
            (c.alpha[2] - want[2]).abs() > 5.0 * c.alpha_std_error[2],
            "LS {:?} +- {:?}",
            c.alpha,
            c.alpha_std_error
        );
        assert_eq!(c.iv_samples, c.samples - 1);
        // Without noise both are exact.
        let c = calibrate(&closed_loop(want, 3000, [0.0; 3])).unwrap();
        for (got, want) in c.alpha_iv.unwrap().iter().zip(want) {
            assert!((got - want).abs() < 1e-9);
        }
    }

    #[test]
    fn exact_data_gives_exact_coefficients() {
        let c = calibrate(&synthetic([0.8645, 0.8119, 0.4640], 3000, [0.0; 3])).unwrap();
        for (got, want) in c.alpha.iter().zip([0.8645, 0.8119, 0.4640]) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        assert!(
            c.residual_rms.iter().all(|r| *r < 1e-9),
            "{:?}",
            c.residual_rms
        );
        assert_eq!(c.samples, 2999);
    }

    #[test]
    fn tracks_pool_without_pairs_across_them() {
        let a = synthetic([0.8645, 0.8119, 0.4640], 500, [0.0; 3]);
        // The same run 5 m away, right after: a pair across the two tracks
        // would be a 5 m jump in one step and spoil the fit.
        let b: Vec<_> = a
            .iter()
            .map(|s| CalibrationSample {
                time_s: s.time_s + 500.0 / 30.0,
                pose: [s.pose[0] + 5.0, s.pose[1], s.pose[2]],
                ..*s
            })
            .collect();
        let c = calibrate_tracks(&[&a, &b]).unwrap();
        assert_eq!(c.samples, 2 * 499);
        for (got, want) in c.alpha.iter().zip([0.8645, 0.8119, 0.4640]) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        let joined: Vec<_> = a.iter().chain(&b).copied().collect();
        assert!((calibrate(&joined).unwrap().alpha[0] - 0.8645).abs() > 0.01);
    }

    #[test]
    fn noisy_data_within_one_percent() {
        let c = calibrate(&synthetic(
            [0.8645, 0.8119, 0.4640],
            30_000,
            [0.002, 0.002, 0.01],
        ))
        .unwrap();
        for (got, want) in c.alpha.iter().zip([0.8645, 0.8119, 0.4640]) {
            assert!((got / want - 1.0).abs() < 0.01, "{got} vs {want}");
        }
        assert!(c.residual_rms[0] > 0.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert_eq!(calibrate(&[]), Err(CalibrationError::TooFewSamples(0)));
        let still: Vec<_> = (0..10)
            .map(|k| CalibrationSample {
                time_s: k as f64,
                pose: [0.0; 3],
                command: [0.0, 0.0],
            })
            .collect();
        assert!(matches!(
            calibrate(&still),
            Err(CalibrationError::NotExcited(_))
        ));
    }

    #[test]
    fn trajectory_error_of_identical_and_shifted_paths() {
        let a: Vec<[f64; 2]> = (0..100).map(|k| [0.01 * k as f64, 0.0]).collect();
        assert_eq!(trajectory_error_m(&a, &a), Some(0.0));
        let shifted: Vec<[f64; 2]> = a.iter().map(|p| [p[0], p[1] + 0.03]).collect();
        assert!((trajectory_error_m(&a, &shifted).unwrap() - 0.03).abs() < 1e-12);
        // Sampled at other times along the same path: still zero.
        let resampled: Vec<[f64; 2]> = (0..37).map(|k| [0.0261 * k as f64, 0.0]).collect();
        assert!(trajectory_error_m(&a, &resampled).unwrap() < 1e-12);
        assert_eq!(trajectory_error_m(&[], &a), None);
    }
}
