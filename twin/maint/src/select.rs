//! Which robots may take part in an experiment: only those whose battery
//! lasts the whole of it, with the drive there and back.
//!
//! The energy a robot needs is bounded by driving flat out for the whole
//! cycle: `t (drive-in + experiment + return) x I(top speed)`, with `I` the
//! firmware's load model at the robot model's top speed (both wheels at the
//! wheel limit: 0.56 A for a GRITSBot X), plus a reserve. A robot is
//! eligible when its state of charge covers it:
//!
//! ```text
//! soc >= reserve + I_max t / Q
//! ```
//!
//! and the experiment takes the eligible robots with the most charge.

use twin_core::battery::Batteries;

/// The bound of a cycle's energy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyBudget {
    /// Current drawn while driving flat out (A).
    pub drive_amps: f64,
    /// The longest a cycle's driving may take (s): the drive-in's and the
    /// return's time limits and the experiment's duration.
    pub drive_s: f64,
    /// State of charge kept in reserve.
    pub reserve_soc: f64,
}

/// Capacity of a robot's cell (A s).
pub const CAPACITY_AMP_SECS: f64 = twin_core::battery::CAPACITY_MAH as f64 * 3.6;

impl EnergyBudget {
    /// The budget of a cycle of `drive_s` seconds for robots whose top
    /// speed command is `[v_max_mps, 0]`, measured with `batteries`' load
    /// model.
    #[must_use]
    pub fn new(batteries: &Batteries, v_max_mps: f64, drive_s: f64, reserve_soc: f64) -> Self {
        Self {
            drive_amps: batteries.load_amps([v_max_mps, 0.0]),
            drive_s,
            reserve_soc,
        }
    }

    /// The state of charge a robot needs to start the cycle.
    #[must_use]
    pub fn required_soc(&self) -> f64 {
        self.reserve_soc + self.drive_amps * self.drive_s / CAPACITY_AMP_SECS
    }

    /// Whether a robot at `soc` may take part.
    #[must_use]
    pub fn allows(&self, soc: f64) -> bool {
        soc >= self.required_soc()
    }
}

/// Picks `k` robots among `candidates` (`(index, soc)`, any order): the
/// eligible ones with the most charge, ties to the lower index; returned
/// in index order. `None` when fewer than `k` are eligible.
#[must_use]
pub fn choose(candidates: &[(usize, f64)], k: usize, budget: &EnergyBudget) -> Option<Vec<usize>> {
    let mut eligible: Vec<(usize, f64)> = candidates
        .iter()
        .copied()
        .filter(|(_, soc)| budget.allows(*soc))
        .collect();
    if eligible.len() < k {
        return None;
    }
    eligible.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut chosen: Vec<usize> = eligible.into_iter().take(k).map(|(i, _)| i).collect();
    chosen.sort_unstable();
    Some(chosen)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_low_robot_is_left_out() {
        let budget = EnergyBudget {
            drive_amps: 0.56,
            drive_s: 300.0,
            reserve_soc: 0.05,
        };
        // 0.05 + 0.56 x 300 / 1440 = 0.1667.
        assert!((budget.required_soc() - (0.05 + 168.0 / 1440.0)).abs() < 1e-12);
        let c = [(0, 0.9), (1, 0.12), (2, 0.5), (3, 0.5)];
        assert_eq!(choose(&c, 3, &budget), Some(vec![0, 2, 3]));
        assert_eq!(choose(&c, 2, &budget), Some(vec![0, 2]));
        assert_eq!(choose(&c, 4, &budget), None);
    }
}
