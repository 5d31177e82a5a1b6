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

/// Wraps an angle difference into (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a.rem_euclid(t);
    if w > std::f64::consts::PI { w - t } else { w }
}

/// Least-squares gap coefficients from consecutive samples of one robot.
/// Pairs with a non-positive time step are skipped.
pub fn calibrate(samples: &[CalibrationSample]) -> Result<Calibration, CalibrationError> {
    if samples.len() < 3 {
        return Err(CalibrationError::TooFewSamples(samples.len()));
    }
    // Sums for the three one-column regressions.
    let mut xx = [0.0f64; 3];
    let mut xy = [0.0f64; 3];
    let mut yy = [0.0f64; 3];
    let mut n = 0usize;
    for w in samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let dt = b.time_s - a.time_s;
        if !(dt > 0.0) {
            continue;
        }
        let (s, c) = a.pose[2].sin_cos();
        let model = [a.command[0] * c, a.command[0] * s, a.command[1]];
        let observed = [
            (b.pose[0] - a.pose[0]) / dt,
            (b.pose[1] - a.pose[1]) / dt,
            wrap(b.pose[2] - a.pose[2]) / dt,
        ];
        for i in 0..3 {
            xx[i] += model[i] * model[i];
            xy[i] += model[i] * observed[i];
            yy[i] += observed[i] * observed[i];
        }
        n += 1;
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
    Ok(Calibration {
        alpha,
        residual_rms,
        alpha_std_error,
        samples: n,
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

    #[test]
    fn wrap_is_into_minus_pi_pi() {
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-0.1) + 0.1).abs() < 1e-12);
    }
}
