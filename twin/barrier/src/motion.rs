//! How a unicycle command moves the certified projection point.
//!
//! The default is the textbook map `u = R(theta) [v, d omega]` (`twin-control`'s
//! `uni_to_si` / `si_to_uni`): exact in continuous time for an ideal
//! unicycle. Two optional refinements, set with
//! [`BarrierConfigBuilder::unicycle_gap`](crate::BarrierConfigBuilder::unicycle_gap)
//! and [`BarrierConfigBuilder::step_s`](crate::BarrierConfigBuilder::step_s),
//! make the point move as certified on a robot whose model is known:
//!
//! - **Gap** `alpha = [a1, a2, a3]`: the robot moves with
//!   `x' = a1 v cos th, y' = a2 v sin th, th' = a3 omega` (the Robotarium
//!   paper's sim-to-hardware gap). Then `u = v a + omega b` with
//!   `a = (a1 c, a2 s)` and `b = d a3 (-s, c)`, a linear map with determinant
//!   `d a3 (a1 c^2 + a2 s^2) > 0`: invertible at every heading.
//! - **Step** `dt`: the robot holds the command for `dt` (zero-order hold)
//!   and its axle moves by `dt v a` while its heading turns by
//!   `phi = dt a3 omega` (an Euler step of the axle, exact rotation: what the
//!   twin's rapier world integrates). The point then moves by
//!   `dt v a + d ((cos phi - 1) c + sin phi n)`, not `dt u`: the
//!   continuous map leaves a chord error of about `d phi^2 / 2` per step
//!   (0.2-0.4 mm at 0.1 m/s and 3 rad/s, enough to step inside the certified
//!   set). With the step set, `u` is the point's mean velocity over the step,
//!   `(p(k+1) - p(k)) / dt`, and the inverse map solves for the command that
//!   moves it exactly by `dt u`, so the Euler safety argument of the crate
//!   docs holds for unicycles too.
//!
//! The wheel-limit rows stay those of the linear (continuous) map; the step
//! correction adds a second-order term to the wheel speeds, so where the
//! exact command would exceed the wheel limits the output is moved back
//! along the segment towards the linear command (which meets them) just far
//! enough: never outside the limits, exact whenever the limits allow.

use twin_control::mapping::{si_to_uni, uni_to_si};

use crate::config::DriveLimits;

/// The map between unicycle commands and projection-point velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct UnicycleMotion {
    pub d: f64,
    pub gap: [f64; 3],
    pub step_s: Option<f64>,
}

impl UnicycleMotion {
    fn ideal(&self) -> bool {
        self.gap == [1.0; 3]
    }

    /// `(a, b)`: `u = v a + omega b` in continuous time.
    fn columns(&self, theta: f64) -> ([f64; 2], [f64; 2]) {
        let (s, c) = theta.sin_cos();
        let [a1, a2, a3] = self.gap;
        ([a1 * c, a2 * s], [-self.d * a3 * s, self.d * a3 * c])
    }

    /// Rows of the inverse linear map: `v = m_v^T u`, `omega = m_w^T u`.
    pub(crate) fn inverse_rows(&self, theta: f64) -> ([f64; 2], [f64; 2]) {
        let (s, c) = theta.sin_cos();
        if self.ideal() {
            return ([c, s], [-s / self.d, c / self.d]);
        }
        let ([ax, ay], [bx, by]) = self.columns(theta);
        let det = ax * by - ay * bx;
        ([by / det, -bx / det], [-ay / det, ax / det])
    }

    /// Mean velocity of the projection point under `cmd` at heading `theta`.
    pub(crate) fn forward(&self, cmd: [f64; 2], pose: [f64; 3]) -> [f64; 2] {
        match self.step_s {
            None if self.ideal() => uni_to_si(cmd, pose, self.d),
            None => {
                let (a, b) = self.columns(pose[2]);
                [cmd[0] * a[0] + cmd[1] * b[0], cmd[0] * a[1] + cmd[1] * b[1]]
            }
            Some(dt) => {
                let (s, c) = pose[2].sin_cos();
                let (a, _) = self.columns(pose[2]);
                let phi = dt * self.gap[2] * cmd[1];
                let (sp, cp) = phi.sin_cos();
                // d (c(th + phi) - c(th)) = d ((cos phi - 1) c + sin phi n).
                let k = self.d / dt;
                [
                    cmd[0] * a[0] + k * ((cp - 1.0) * c - sp * s),
                    cmd[0] * a[1] + k * ((cp - 1.0) * s + sp * c),
                ]
            }
        }
    }

    /// The linear (continuous-time) inverse.
    fn linear_inverse(&self, u: [f64; 2], pose: [f64; 3]) -> [f64; 2] {
        if self.ideal() {
            return si_to_uni(u, pose, self.d);
        }
        let (mv, mw) = self.inverse_rows(pose[2]);
        [mv[0] * u[0] + mv[1] * u[1], mw[0] * u[0] + mw[1] * u[1]]
    }

    /// The command whose point velocity is `u` (see the module docs for
    /// the wheel limits). Always finite for finite input.
    pub(crate) fn inverse(
        &self,
        u: [f64; 2],
        pose: [f64; 3],
        limits: Option<DriveLimits>,
    ) -> [f64; 2] {
        let lin = self.linear_inverse(u, pose);
        let Some(dt) = self.step_s else { return lin };
        let Some(exact) = self.step_inverse(u, pose, dt) else {
            return lin;
        };
        let Some(dl) = limits else { return exact };
        // Largest t in [0, 1] with lin + t (exact - lin) inside the wheel
        // limits |v +- (l/2) omega| <= w (lin meets them: the QP's rows).
        let half = 0.5 * dl.base_length_m;
        let w = dl.wheel_speed_limit_mps;
        let mut t: f64 = 1.0;
        for (sv, sw) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let f = |c: [f64; 2]| sv * c[0] + sw * half * c[1];
            let (fl, fe) = (f(lin), f(exact));
            if fe > w && fe > fl {
                t = t.min((w - fl) / (fe - fl));
            }
        }
        let t = t.clamp(0.0, 1.0);
        [
            lin[0] + t * (exact[0] - lin[0]),
            lin[1] + t * (exact[1] - lin[1]),
        ]
    }

    /// Solve `forward(cmd) = u` for the step map: with `Delta = dt u` in the
    /// heading frame `(c, n)`, `Delta_c = dt v (a.c) - d (1 - cos phi)` and
    /// `Delta_n = dt v (a.n) + d sin phi`. A fixed point in `(v, phi)`; `None`
    /// when it does not converge (a step longer than the point can reach).
    fn step_inverse(&self, u: [f64; 2], pose: [f64; 3], dt: f64) -> Option<[f64; 2]> {
        let (s, c) = pose[2].sin_cos();
        let [a1, a2, a3] = self.gap;
        let ac = a1 * c * c + a2 * s * s;
        let an = (a2 - a1) * s * c;
        let dc = dt * (c * u[0] + s * u[1]);
        let dn = dt * (-s * u[0] + c * u[1]);
        let d = self.d;
        let mut v = dc / (dt * ac);
        let mut phi = 0.0;
        for _ in 0..50 {
            let x = (dn - dt * v * an) / d;
            // NaN as well: no angle has that sine.
            if x.is_nan() || x.abs() >= 1.0 {
                return None;
            }
            let phi_new = x.asin();
            let v_new = (dc + d * (1.0 - phi_new.cos())) / (dt * ac);
            let done =
                (phi_new - phi).abs() <= 1e-15 && (v_new - v).abs() <= 1e-15 * (1.0 + v.abs());
            phi = phi_new;
            v = v_new;
            if done {
                break;
            }
        }
        let cmd = [v, phi / (dt * a3)];
        let back = self.forward(cmd, pose);
        let err = (back[0] - u[0]).hypot(back[1] - u[1]);
        (cmd[0].is_finite() && cmd[1].is_finite() && err <= 1e-9 * (1.0 + u[0].hypot(u[1])))
            .then_some(cmd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_map_inverts_and_predicts_the_zero_order_hold() {
        let m = UnicycleMotion {
            d: 0.05,
            gap: [0.8645, 0.8119, 0.4640],
            step_s: Some(1.0 / 30.0),
        };
        for (k, u) in [
            [0.1, 0.0],
            [0.07, -0.1],
            [-0.1, 0.1],
            [0.0, 0.0],
            [0.02, 0.13],
        ]
        .iter()
        .enumerate()
        {
            let pose = [0.3, -0.2, -3.0 + 1.3 * k as f64];
            let cmd = m.inverse(*u, pose, None);
            // Integrate the hold: axle Euler step, exact rotation.
            let dt = 1.0 / 30.0;
            let (s, c) = pose[2].sin_cos();
            let th = pose[2] + dt * m.gap[2] * cmd[1];
            let x = [
                pose[0] + dt * m.gap[0] * cmd[0] * c,
                pose[1] + dt * m.gap[1] * cmd[0] * s,
            ];
            let p0 = [pose[0] + m.d * c, pose[1] + m.d * s];
            let p1 = [x[0] + m.d * th.cos(), x[1] + m.d * th.sin()];
            let moved = [(p1[0] - p0[0]) / dt, (p1[1] - p0[1]) / dt];
            assert!(
                (moved[0] - u[0]).abs() < 1e-12 && (moved[1] - u[1]).abs() < 1e-12,
                "{moved:?} {u:?}"
            );
        }
        let ideal = UnicycleMotion {
            d: 0.05,
            gap: [1.0; 3],
            step_s: None,
        };
        let pose = [0.0, 0.0, 0.7];
        assert_eq!(
            ideal.forward([0.1, 1.0], pose),
            uni_to_si([0.1, 1.0], pose, 0.05)
        );
        let g = UnicycleMotion { step_s: None, ..m };
        let u = g.forward([0.1, 1.0], pose);
        let back = g.inverse(u, pose, None);
        assert!((back[0] - 0.1).abs() < 1e-12 && (back[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn step_inverse_stays_within_the_wheel_limits() {
        let m = UnicycleMotion {
            d: 0.05,
            gap: [1.0; 3],
            step_s: Some(1.0 / 30.0),
        };
        let dl = DriveLimits {
            base_length_m: 0.035,
            wheel_speed_limit_mps: 0.1,
        };
        let pose = [0.0, 0.0, 0.0];
        // The linear command of u = (0.08, 0.06) is v 0.08, omega 1.2: wheel 0.101 > 0.1,
        // so start from one exactly at the limit.
        let lin = [0.1 - 0.0175 * 1.0, 1.0];
        let u = uni_to_si(lin, pose, 0.05);
        let cmd = m.inverse(u, pose, Some(dl));
        assert!(cmd[0] + 0.0175 * cmd[1].abs() <= 0.1 + 1e-15, "{cmd:?}");
    }
}
