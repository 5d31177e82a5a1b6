//! One experiment run as a maintenance cycle (`twin run --cycle`, a
//! script's run, a service's run): the experiment's own robots on charging
//! pads, and what the cycle did, for `cycle.json`.
//!
//! The pads are the scene's `[[chargers]]` when it has one per robot, else
//! the testbed's charger slots set in from the walls as `twin operate` sets
//! them ([`pads`]). Robots too low to drive a whole cycle at top speed and
//! keep the reserve are refused, by name.

use serde::Serialize;
use twin_core::RobotId;
use twin_core::battery::Cell;
use twin_core::scene::{Charger, RobotKind, Scene};

use crate::cycle::{CycleEvent, CycleOutcome, CycleSettings, RobotOutcome};
use crate::fleet::Fleet;
use crate::operate::{MAX_PADS, OperateSettings, pad_inset_m, pads};
use crate::select::EnergyBudget;

/// The pads a cycle of `scene` uses.
///
/// # Errors
/// More robots than the scene has pads and the testbed has slots.
pub fn cycle_pads(scene: &Scene) -> Result<Vec<Charger>, String> {
    let n = scene.robots.len();
    if scene.chargers.len() >= n {
        return Ok(scene.chargers.clone());
    }
    if n > MAX_PADS {
        return Err(format!(
            "a maintenance cycle docks each robot on a pad: {n} robots need {n} [[chargers]] (the scene has {}; the testbed's reachable slots are {MAX_PADS})",
            scene.chargers.len()
        ));
    }
    Ok(pads(scene.arena.boundary, n, pad_inset_m(scene)))
}

/// The scene's robots on their pads (robot `i` on pad `i`), with their
/// ids, kinds and charges, ready for a cycle of `settings`.
///
/// # Errors
/// Too few pads (see [`cycle_pads`]), or robots too low for the cycle.
pub fn experiment_fleet(scene: &Scene, settings: &CycleSettings) -> Result<Fleet, String> {
    let pads = cycle_pads(scene)?;
    let n = scene.robots.len();
    let mut fleet = Fleet::on_pads(n, pads, &scene.model, 1.0, RobotKind::Virtual);
    for (i, r) in scene.robots.iter().enumerate() {
        fleet.robots[i].id = r.id;
        fleet.robots[i].kind = r.kind;
        fleet.batteries.set_cell(i, Cell::new(r.soc));
    }
    let budget = EnergyBudget::new(
        &fleet.batteries,
        scene.model.max_speed_mps,
        settings.drive_in_limit_s + scene.duration_s + settings.dock_limit_s,
        OperateSettings::default().reserve_soc,
    );
    let low: Vec<String> = (0..n)
        .filter(|&i| !budget.allows(fleet.soc(i)))
        .map(|i| {
            format!(
                "robot {} ({:.0} %)",
                fleet.robots[i].id,
                100.0 * fleet.soc(i)
            )
        })
        .collect();
    if !low.is_empty() {
        return Err(format!(
            "too low to drive a whole maintenance cycle (it needs {:.0} % charge): {}",
            100.0 * budget.required_soc(),
            low.join(", ")
        ));
    }
    Ok(fleet)
}

/// How one robot's cycle ended, for reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleRobotReport {
    pub id: RobotId,
    pub kind: RobotKind,
    pub outcome: RobotOutcome,
    /// Docking rounds it needed.
    pub dock_rounds: u32,
}

/// What one experiment's cycle did (`cycle.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    /// The pads' centres.
    pub pads: Vec<[f64; 2]>,
    pub robots: Vec<CycleRobotReport>,
    pub drive_in_steps: u64,
    /// Whether every robot reached its initial conditions.
    pub drive_in_done: bool,
    pub experiment_steps: u64,
    pub return_steps: u64,
    pub events: Vec<CycleEvent>,
}

impl CycleReport {
    /// The report of `outcome`, a cycle of `fleet`'s robots.
    #[must_use]
    pub fn new(outcome: &CycleOutcome, fleet: &Fleet) -> Self {
        Self {
            pads: fleet.pads().iter().map(|p| p.position).collect(),
            robots: outcome
                .robots
                .iter()
                .map(|r| CycleRobotReport {
                    id: fleet.robots[r.robot].id,
                    kind: fleet.robots[r.robot].kind,
                    outcome: r.outcome,
                    dock_rounds: r.dock_rounds,
                })
                .collect(),
            drive_in_steps: outcome.drive_in_steps,
            drive_in_done: outcome.drive_in_done,
            experiment_steps: outcome.experiment_steps,
            return_steps: outcome.return_steps,
            events: outcome.events.clone(),
        }
    }

    /// Robots docked on a pad and charging.
    #[must_use]
    pub fn docked(&self) -> usize {
        self.robots
            .iter()
            .filter(|r| matches!(r.outcome, RobotOutcome::Docked { .. }))
            .count()
    }

    /// One line for the run's report.
    #[must_use]
    pub fn line(&self, dt_s: f64) -> String {
        format!(
            "  cycle: drive-in {} ({:.1} s), experiment {:.1} s, return {:.1} s; {}/{} robots docked and charging\n",
            if self.drive_in_done {
                "done"
            } else {
                "not done"
            },
            self.drive_in_steps as f64 * dt_s,
            self.experiment_steps as f64 * dt_s,
            self.return_steps as f64 * dt_s,
            self.docked(),
            self.robots.len()
        )
    }
}
