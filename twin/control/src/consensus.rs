//! Consensus over a communication graph: positions, scalars, headings.
//!
//! Robot `i` only uses the values of its neighbours `N_i` (a
//! [`Laplacian`](crate::graph::Laplacian)'s `neighbours(i)`, or a
//! delta-disk). With unit weights the stacked dynamics are `x' = -L x`,
//! which, on a connected graph, drives every value to the average of the
//! initial ones (the average is invariant).

use crate::wrap_angle;

/// The consensus velocity of robot `i` (rps `consensus.py`):
/// `u_i = sum_{j in N_i} (x_j - x_i)` (m/s for positions in m and unit
/// weights of 1/s).
#[must_use]
pub fn consensus_velocity(positions: &[[f64; 2]], i: usize, neighbours: &[usize]) -> [f64; 2] {
    let p = positions[i];
    neighbours.iter().fold([0.0, 0.0], |u, &j| {
        [u[0] + positions[j][0] - p[0], u[1] + positions[j][1] - p[1]]
    })
}

/// Consensus that stops short: `u_i = sum_{j in N_i} max(0, |x_ij| - s)
/// x_ij / |x_ij|` with `x_ij = x_j - x_i`: each neighbour pulls like
/// [`consensus_velocity`] (less `s` along the line) until it is within the
/// standoff `s` (m), then not at all. With `s = 0` it is plain consensus up
/// to the weights (unit pull per metre); with `s` at least the safety
/// distance the robots meet and then hold still, instead of pressing on
/// the barriers, which turn the pressure into a drift of the whole group.
#[must_use]
pub fn consensus_velocity_with_standoff(
    positions: &[[f64; 2]],
    i: usize,
    neighbours: &[usize],
    standoff_m: f64,
) -> [f64; 2] {
    let p = positions[i];
    neighbours.iter().fold([0.0, 0.0], |u, &j| {
        let d = [positions[j][0] - p[0], positions[j][1] - p[1]];
        let r = d[0].hypot(d[1]);
        if r <= standoff_m || r == 0.0 {
            return u;
        }
        let k = (r - standoff_m) / r;
        [u[0] + k * d[0], u[1] + k * d[1]]
    })
}

/// The consensus rate of a scalar value: `v_i' = sum_{j in N_i} (v_j - v_i)`.
#[must_use]
pub fn scalar_consensus_rate(values: &[f64], i: usize, neighbours: &[usize]) -> f64 {
    neighbours.iter().map(|&j| values[j] - values[i]).sum()
}

/// The passivity-based attitude synchronization law on SO(2) (Hatanaka,
/// Igarashi, Fujita and Spong, "Passivity-based pose synchronization in
/// three dimensions", IEEE TAC 2012, in the plane): with a common reference
/// turn rate `omega_d`,
///
/// ```text
/// omega_i = omega_d + k sum_{j in N_i} sin(theta_j - theta_i)
/// ```
///
/// `sin(theta_j - theta_i)` is the vee of the skew part of `R_i^T R_j`, so
/// robot `i` needs only the relative headings of its neighbours. On a
/// connected graph the headings synchronize from any start within an open
/// half circle. Returns `omega_i` (rad/s).
#[must_use]
pub fn attitude_sync_rate(
    headings_rad: &[f64],
    i: usize,
    neighbours: &[usize],
    gain: f64,
    reference_rate_radps: f64,
) -> f64 {
    let t = headings_rad[i];
    reference_rate_radps
        + gain
            * neighbours
                .iter()
                .map(|&j| (headings_rad[j] - t).sin())
                .sum::<f64>()
}

/// The spread of a set of headings: the largest wrapped difference
/// `|wrap(theta_i - theta_j)|` over all pairs (rad); 0 for fewer than two.
#[must_use]
pub fn heading_spread_rad(headings_rad: &[f64]) -> f64 {
    let mut spread: f64 = 0.0;
    for (k, a) in headings_rad.iter().enumerate() {
        for b in &headings_rad[k + 1..] {
            spread = spread.max(wrap_angle(a - b).abs());
        }
    }
    spread
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::Laplacian;

    #[test]
    fn consensus_by_hand() {
        let p = [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]];
        // Robot 0 with neighbours 1 and 2: (1, 0) + (0, 2).
        assert_eq!(consensus_velocity(&p, 0, &[1, 2]), [1.0, 2.0]);
        assert_eq!(consensus_velocity(&p, 1, &[]), [0.0, 0.0]);
        assert_eq!(scalar_consensus_rate(&[1.0, 4.0, 6.0], 1, &[0, 2]), -1.0);
    }

    #[test]
    fn standoff_by_hand() {
        let p = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.2]];
        // Robot 1 pulls by 1 - 0.3 along x; robot 2 is within the standoff.
        let u = consensus_velocity_with_standoff(&p, 0, &[1, 2], 0.3);
        assert!((u[0] - 0.7).abs() < 1e-12 && u[1] == 0.0, "{u:?}");
        assert_eq!(
            consensus_velocity_with_standoff(&p, 0, &[1, 2], 0.0),
            [1.0, 0.2]
        );
    }

    #[test]
    fn consensus_keeps_the_average_and_converges_on_a_cycle() {
        let l = Laplacian::cycle(6).unwrap();
        let mut v = vec![0.0, 1.0, 5.0, -2.0, 3.0, 2.0];
        let mean: f64 = v.iter().sum::<f64>() / 6.0;
        for _ in 0..3000 {
            let rates: Vec<f64> = (0..6)
                .map(|i| scalar_consensus_rate(&v, i, &l.neighbours(i)))
                .collect();
            v.iter_mut().zip(&rates).for_each(|(x, r)| *x += 0.01 * r);
        }
        assert!(v.iter().all(|x| (x - mean).abs() < 1e-6), "{v:?}");
    }

    #[test]
    fn attitude_sync_by_hand_and_on_c9() {
        // Neighbours at +0.5 and -0.2 from 0: k (sin 0.5 + sin -0.2) + 0.3.
        let r = attitude_sync_rate(&[0.0, 0.5, -0.2], 0, &[1, 2], 2.0, 0.3);
        assert!((r - (0.3 + 2.0 * (0.5f64.sin() - 0.2f64.sin()))).abs() < 1e-12);
        // C_9 from headings within a half circle: the spread goes to 0 and
        // every heading turns at the reference rate.
        let l = Laplacian::cycle(9).unwrap();
        let mut t: Vec<f64> = (0..9).map(|i| -1.2 + 0.3 * ((i * 4) % 9) as f64).collect();
        for _ in 0..6000 {
            let w: Vec<f64> = (0..9)
                .map(|i| attitude_sync_rate(&t, i, &l.neighbours(i), 1.0, 0.2))
                .collect();
            t.iter_mut().zip(&w).for_each(|(x, r)| *x += 0.01 * r);
        }
        assert!(heading_spread_rad(&t) < 1e-6, "{t:?}");
    }

    #[test]
    fn spread_wraps() {
        assert!(
            (heading_spread_rad(&[3.1, -3.1, 3.0]) - (2.0 * std::f64::consts::PI - 6.1)).abs()
                < 1e-12
        );
        assert_eq!(heading_spread_rad(&[1.0]), 0.0);
    }
}
