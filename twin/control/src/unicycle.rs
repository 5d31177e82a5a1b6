//! Unicycle controllers, as in the testbed's simulator.

/// The CLF unicycle position controller (rps
/// `create_clf_unicycle_position_controller`, defaults `linear_gain = 0.8`,
/// `angular_gain = 3`): with `e` the position error and `phi` its bearing
/// relative to the heading, `v = k_v |e| cos(phi)` and
/// `omega = k_w |e| sin(phi)`. Returns `[v_mps, omega_radps]`.
#[must_use]
pub fn clf_position(
    pose: [f64; 3],
    goal: [f64; 2],
    linear_gain: f64,
    angular_gain: f64,
) -> [f64; 2] {
    let ex = goal[0] - pose[0];
    let ey = goal[1] - pose[1];
    let dist = ex.hypot(ey);
    let phi = ey.atan2(ex) - pose[2];
    [
        linear_gain * dist * phi.cos(),
        angular_gain * dist * phi.sin(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clf_position_by_hand() {
        // Goal 1 m straight ahead: full speed, no turn.
        let u = clf_position([0.0, 0.0, 0.0], [1.0, 0.0], 0.8, 3.0);
        assert!((u[0] - 0.8).abs() < 1e-12 && u[1].abs() < 1e-12);
        // Goal 0.5 m to the left: no forward speed, turn left at 3 * 0.5.
        let u = clf_position([0.0, 0.0, 0.0], [0.0, 0.5], 0.8, 3.0);
        assert!(u[0].abs() < 1e-12 && (u[1] - 1.5).abs() < 1e-12, "{u:?}");
    }
}
