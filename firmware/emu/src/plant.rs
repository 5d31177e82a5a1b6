//! The simulated robot body: what the wheels really do to the pose.
//!
//! Each step takes the wheel speeds the steppers run (already quantized to the step
//! timer by the motor model), turns them into wheel travel in whole steps of
//! 1/60 revolution, adds relative slip noise, and integrates the paper's unicycle
//! with its measured gap:
//!
//! ```text
//! x' = a1 v cos(theta),  y' = a2 v sin(theta),  theta' = a3 omega
//! ```
//!
//! where `v = (d_l + d_r) / (2 dt)` and `omega = (d_r - d_l) / (b dt)` with wheel base
//! `b = 0.11 m / pi`. A wheel that stands still does not slip.

use firmware::motor::{STEPS_PER_REV, WHEEL_BASE_M, WHEEL_CIRCUMFERENCE_M, WheelRps};
use firmware::time::Duration;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::{PlantConfig, Pose2};

/// Step size that [`PlantConfig::slip_std`] refers to, in seconds.
const SLIP_REFERENCE_SECS: f64 = 0.005;

/// One robot's body.
#[derive(Clone, Debug)]
pub struct Plant {
    pose: Pose2,
    config: PlantConfig,
    step_fraction: [f64; 2],
    rng: ChaCha8Rng,
    travelled_m: f64,
}

impl Plant {
    /// A body at `pose`, drawing its noise from `rng`.
    pub fn new(pose: Pose2, config: PlantConfig, rng: ChaCha8Rng) -> Self {
        Self {
            pose,
            config,
            step_fraction: [0.0; 2],
            rng,
            travelled_m: 0.0,
        }
    }

    /// The true pose (what a perfect motion-capture system would see).
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Total distance the robot's centre moved, in metres.
    pub fn travelled_m(&self) -> f64 {
        self.travelled_m
    }

    /// Moves the body for `dt` at wheel speeds `rps` (rev/s).
    pub fn step(&mut self, dt: Duration, rps: WheelRps) {
        let dt_s = dt.as_secs_f64();
        if dt_s <= 0.0 {
            return;
        }
        let left = self.wheel_travel_m(0, rps.left as f64, dt_s);
        let right = self.wheel_travel_m(1, rps.right as f64, dt_s);
        let ds = 0.5 * (left + right);
        let dtheta = (right - left) / WHEEL_BASE_M as f64;
        let [a1, a2, a3] = self.config.gap;
        let mid = self.pose.theta_rad + 0.5 * a3 * dtheta;
        let dx = a1 * ds * mid.cos();
        let dy = a2 * ds * mid.sin();
        self.pose.x_m += dx;
        self.pose.y_m += dy;
        self.pose.theta_rad = twin_control::wrap_angle(self.pose.theta_rad + a3 * dtheta);
        self.travelled_m += dx.hypot(dy);
    }

    /// One wheel's travel in metres over `dt_s`, in whole steps if configured, with slip.
    fn wheel_travel_m(&mut self, wheel: usize, rps: f64, dt_s: f64) -> f64 {
        if rps == 0.0 || !rps.is_finite() {
            // A stopped stepper holds its position; a partial step is lost.
            self.step_fraction[wheel] = 0.0;
            return 0.0;
        }
        let revs = if self.config.whole_steps {
            let steps = self.step_fraction[wheel] + rps * STEPS_PER_REV as f64 * dt_s;
            let whole = steps.trunc();
            self.step_fraction[wheel] = steps - whole;
            whole / STEPS_PER_REV as f64
        } else {
            rps * dt_s
        };
        if revs == 0.0 {
            return 0.0;
        }
        let slip = if self.config.slip_std > 0.0 {
            let scale = (SLIP_REFERENCE_SECS / dt_s.max(1e-3)).sqrt();
            let n: f64 = StandardNormal.sample(&mut self.rng);
            self.config.slip_std * scale * n
        } else {
            0.0
        };
        revs * WHEEL_CIRCUMFERENCE_M as f64 * (1.0 + slip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn exact() -> PlantConfig {
        PlantConfig {
            gap: [1.0; 3],
            slip_std: 0.0,
            whole_steps: false,
        }
    }

    fn run(plant: &mut Plant, rps: WheelRps, secs: f64) {
        let dt = Duration::from_millis(5);
        for _ in 0..(secs / 0.005).round() as usize {
            plant.step(dt, rps);
        }
    }

    #[test]
    fn straight_line_without_gap_or_noise() {
        let mut p = Plant::new(Pose2::default(), exact(), ChaCha8Rng::seed_from_u64(0));
        run(
            &mut p,
            WheelRps {
                left: 2.0,
                right: 2.0,
            },
            1.0,
        );
        let want = 2.0 * WHEEL_CIRCUMFERENCE_M as f64;
        assert!((p.pose().x_m - want).abs() < 1e-9, "{:?}", p.pose());
        assert!(p.pose().y_m.abs() < 1e-12);
    }

    #[test]
    fn turn_in_place_at_the_gap() {
        let config = PlantConfig {
            gap: [1.0, 1.0, 0.5],
            ..exact()
        };
        let mut p = Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(0));
        // 3.5014 rps in opposite directions turns at 360 deg/s; the gap halves it.
        let r = firmware::motor::TRACK_CIRCUMFERENCE_M / WHEEL_CIRCUMFERENCE_M;
        run(&mut p, WheelRps { left: -r, right: r }, 0.5);
        assert!(
            (p.pose().theta_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-5,
            "{:?}",
            p.pose()
        );
        assert!(p.pose().x_m.abs() < 1e-9);
    }

    #[test]
    fn paper_gap_shortens_the_path() {
        let config = PlantConfig {
            gap: crate::config::PAPER_GAP,
            ..exact()
        };
        let mut p = Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(0));
        run(
            &mut p,
            WheelRps {
                left: 3.0,
                right: 3.0,
            },
            2.0,
        );
        let commanded = 6.0 * WHEEL_CIRCUMFERENCE_M as f64;
        assert!((p.pose().x_m / commanded - 0.8645).abs() < 1e-9);
    }

    #[test]
    fn whole_steps_quantize_position() {
        let config = PlantConfig {
            whole_steps: true,
            ..exact()
        };
        let mut p = Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(0));
        // 0.1 rps = 6 steps/s: in 0.15 s the wheels have made 0.9 steps, so nothing moved.
        run(
            &mut p,
            WheelRps {
                left: 0.1,
                right: 0.1,
            },
            0.15,
        );
        assert_eq!(p.pose().x_m, 0.0);
        run(
            &mut p,
            WheelRps {
                left: 0.1,
                right: 0.1,
            },
            0.05,
        );
        let one_step = WHEEL_CIRCUMFERENCE_M as f64 / 60.0;
        assert!((p.pose().x_m - one_step).abs() < 1e-12, "{:?}", p.pose());
    }

    #[test]
    fn noise_is_seeded_and_does_not_move_a_stopped_robot() {
        let config = PlantConfig {
            slip_std: 0.05,
            ..PlantConfig::default()
        };
        let go = WheelRps {
            left: 2.0,
            right: 2.5,
        };
        let mut a = Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(7));
        let mut b = Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(7));
        let mut c = Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(8));
        for p in [&mut a, &mut b, &mut c] {
            run(p, go, 1.0);
        }
        assert_eq!(a.pose(), b.pose(), "same seed, same path");
        assert_ne!(a.pose(), c.pose(), "another seed, another path");
        let before = a.pose();
        run(&mut a, WheelRps::STOP, 1.0);
        assert_eq!(a.pose(), before);
    }

    #[test]
    fn slip_noise_does_not_depend_on_the_step_size() {
        // Spread of the distance driven over 1 s across 200 seeds, at 1 ms and 10 ms steps.
        let config = PlantConfig {
            gap: [1.0; 3],
            slip_std: 0.05,
            whole_steps: false,
        };
        let spread = |dt_ms: u64| {
            let xs: Vec<f64> = (0..200)
                .map(|seed| {
                    let mut p =
                        Plant::new(Pose2::default(), config, ChaCha8Rng::seed_from_u64(seed));
                    for _ in 0..1000 / dt_ms {
                        p.step(
                            Duration::from_millis(dt_ms),
                            WheelRps {
                                left: 2.0,
                                right: 2.0,
                            },
                        );
                    }
                    p.pose().x_m
                })
                .collect();
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
        };
        let (fine, coarse) = (spread(1), spread(10));
        assert!(
            fine > 0.0 && (fine / coarse - 1.0).abs() < 0.25,
            "1 ms {fine}, 10 ms {coarse}"
        );
    }
}
