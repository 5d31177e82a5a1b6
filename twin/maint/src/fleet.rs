//! The testbed's robots between experiments: where each is, its battery,
//! whether it is in service, and the pads.
//!
//! Robots that sit on their pads are not simulated step by step: their
//! cells are advanced in one exact step over the time they sit
//! ([`Batteries::idle`], exact because the firmware's cell model solves its
//! equations over any step, see `twin_core::battery`). Robots that drive
//! are simulated in a cycle's twin ([`cycle_scene`]), where the robots
//! resting on pads are static obstacles.

use serde::Serialize;
use twin_core::RobotId;
use twin_core::battery::{Batteries, Cell, ChargerState, PowerEvent};
use twin_core::model::RobotModel;
use twin_core::scene::{Charger, Obstacle, RobotKind, RobotSpec, Scene};

/// Why a robot is out of rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutReason {
    /// Its onboard software froze: it stopped answering (no heartbeats).
    Froze,
    /// It did not dock on a working pad after every retry.
    DockingFailed,
    /// Its battery went flat.
    CutOff,
}

impl OutReason {
    /// In words, for reports.
    #[must_use]
    pub fn text(self) -> &'static str {
        match self {
            Self::Froze => "its onboard software froze (no heartbeats)",
            Self::DockingFailed => "it did not dock on a working pad",
            Self::CutOff => "its battery went flat",
        }
    }
}

/// Where a robot is in the rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "state")]
pub enum Service {
    /// In service: resting on pad `pad` (its index).
    OnPad { pad: usize },
    /// Out of rotation since `since_s` for `reason`, until an operator
    /// puts it back on a pad.
    Out { reason: OutReason, since_s: f64 },
}

/// One robot of the testbed.
#[derive(Debug, Clone)]
pub struct FleetRobot {
    /// Robot id (its marker follows).
    pub id: RobotId,
    /// Virtual, or physical (driven through a bridge).
    pub kind: RobotKind,
    /// Its true pose (m, rad).
    pub pose: [f64; 3],
    /// Whether it is in service.
    pub service: Service,
    /// Completed charge cycles: experiments after which it docked and
    /// charged.
    pub charge_cycles: u32,
    /// Cycles it started but did not complete by itself.
    pub failed_cycles: u32,
}

/// The robots, their batteries and the pads.
pub struct Fleet {
    /// The robots, by index.
    pub robots: Vec<FleetRobot>,
    /// Every robot's cell (robot `i` is cell `i`) and the pads as they
    /// really are (faults included).
    pub batteries: Batteries,
    /// Pads known to be broken (a robot reported "charging failed" on them).
    pub pad_out_of_service: Vec<bool>,
    /// The robot model.
    pub model: RobotModel,
}

impl Fleet {
    /// `n` robots (ids `0..n`) resting on the first `n` of `pads`, fully
    /// charged (or at `soc`), all of `kind`.
    ///
    /// # Panics
    /// If there are fewer pads than robots (the caller checks).
    #[must_use]
    pub fn on_pads(
        n: usize,
        pads: Vec<Charger>,
        model: &RobotModel,
        soc: f64,
        kind: RobotKind,
    ) -> Self {
        assert!(pads.len() >= n, "{n} robots, {} pads", pads.len());
        let robots = (0..n)
            .map(|i| FleetRobot {
                id: RobotId(i as u32),
                kind,
                pose: pads[i].pose(),
                service: Service::OnPad { pad: i },
                charge_cycles: 0,
                failed_cycles: 0,
            })
            .collect();
        let cells = (0..n).map(|_| Cell::new(soc)).collect();
        Self {
            robots,
            pad_out_of_service: vec![false; pads.len()],
            batteries: Batteries::with_cells(cells, pads, model),
            model: model.clone(),
        }
    }

    /// The pads.
    #[must_use]
    pub fn pads(&self) -> &[Charger] {
        self.batteries.pads()
    }

    /// Robot `i`'s state of charge.
    #[must_use]
    pub fn soc(&self, i: usize) -> f64 {
        self.batteries.cell(i).soc()
    }

    /// Whether robot `i` is in service.
    #[must_use]
    pub fn in_service(&self, i: usize) -> bool {
        matches!(self.robots[i].service, Service::OnPad { .. })
    }

    /// Pads neither occupied by a resting robot nor known to be broken.
    #[must_use]
    pub fn free_pads(&self) -> Vec<usize> {
        (0..self.pads().len())
            .filter(|&k| {
                !self.pad_out_of_service[k]
                    && !self
                        .robots
                        .iter()
                        .any(|r| r.service == Service::OnPad { pad: k })
            })
            .collect()
    }

    /// Advances robot `i`'s cell by `dt_s` seconds standing still where it
    /// is (exact, one step).
    pub fn idle(&mut self, i: usize, dt_s: f64, events: &mut Vec<PowerEvent>) {
        if dt_s > 0.0 {
            let pose = self.robots[i].pose;
            let _ = self.batteries.idle(i, dt_s, pose, events);
        }
    }

    /// Robot `i`'s charger state.
    #[must_use]
    pub fn charger(&self, i: usize) -> ChargerState {
        self.batteries.cell(i).charger()
    }
}

/// The scene of one cycle: `experiment`'s world, controller, safety and
/// noise with the fleet's robots `chosen` in the experiment's robot slots
/// (robot `chosen[j]` is the experiment's robot `j`), at their current
/// poses, the fleet's pads, and every other robot in the arena (`resting`:
/// on its pad or wherever it dropped out) as a static post of the robot's
/// radius. No initial-pose noise: the
/// robots are where they are.
#[must_use]
pub fn cycle_scene(
    experiment: &Scene,
    fleet: &Fleet,
    chosen: &[usize],
    resting: &[usize],
) -> Scene {
    let mut scene = experiment.clone();
    scene.robots = chosen
        .iter()
        .map(|&i| {
            let r = &fleet.robots[i];
            RobotSpec {
                id: r.id,
                kind: r.kind,
                pose: r.pose,
                marker: r.id.default_marker(),
                soc: fleet.soc(i),
            }
        })
        .collect();
    scene.chargers = fleet.pads().to_vec();
    for &i in resting {
        let p = fleet.robots[i].pose;
        scene.obstacles.push(Obstacle::Point {
            p: [p[0], p[1]],
            radius_m: fleet.model.radius_m(),
        });
    }
    scene.noise.initial_position_std_m = 0.0;
    scene.noise.initial_heading_std_rad = 0.0;
    scene.battery.enabled = true;
    scene
}
