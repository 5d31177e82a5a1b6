//! Continuous operation in simulated time, as the testbed runs for hours:
//! experiments back to back, each a maintenance [cycle](crate::cycle)
//! (drive-in from the chargers, the experiment, the return and docking), a
//! new one every `cycle_s` (the paper's runs: 3 minutes of experiment, 3 of
//! charging), robots on their pads charging in between, with injected
//! faults: a robot's software freezes, a pad fails, a docking misses.
//!
//! An operator is modelled as the testbed's are: robots out of rotation
//! (frozen, flat, not docked) and failed pads are put right at the next
//! cycle's start, each an intervention with its reason. Robots too low for
//! a whole cycle are not chosen ([`select`](crate::select)); an experiment
//! with too few robots ready waits for the next cycle (a skipped cycle).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use twin_core::RobotId;
use twin_core::battery::PowerEvent;
use twin_core::control::Controller;
use twin_core::pipeline::{SafetyStage, StepRecord, TwinError};
use twin_core::scene::{Charger, RobotKind, Scene};

use crate::cycle::{CycleFaults, CycleSettings, RobotOutcome, run_cycle};
use crate::fleet::{Fleet, Service};
use crate::select::{EnergyBudget, choose};
use crate::slots::slot_chargers;

/// How often faults happen.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct FaultRates {
    /// Chance that a robot's software freezes during an experiment it runs
    /// (per robot and experiment); it freezes at a uniformly drawn time of
    /// the experiment.
    pub freeze: f64,
    /// Chance that the pad a robot first docks on fails as it arrives.
    pub pad: f64,
    /// Chance that a robot misses its pad on its first docking.
    pub miss: f64,
}

/// How an operation runs.
#[derive(Debug, Clone, PartialEq)]
pub struct OperateSettings {
    /// Robots of the fleet.
    pub robots: usize,
    /// Charging pads (at least `robots`).
    pub chargers: usize,
    /// Simulated time to operate (s).
    pub duration_s: f64,
    /// Experiment time of one cycle (s; the experiment's scene gives its
    /// controller, its robots' initial conditions and its settings).
    pub experiment_s: f64,
    /// A new experiment starts every this long (s); the robots charge in
    /// what the cycle leaves (a cycle that takes longer delays the next).
    pub cycle_s: f64,
    /// State of charge of every robot at the start.
    pub initial_soc: f64,
    /// State of charge a robot must keep after a whole cycle of driving.
    pub reserve_soc: f64,
    pub faults: FaultRates,
    pub cycle: CycleSettings,
    /// Battery samples every this long (s).
    pub trace_every_s: f64,
    pub seed: u64,
}

impl Default for OperateSettings {
    fn default() -> Self {
        Self {
            robots: 3,
            chargers: 3,
            duration_s: 4.0 * 3600.0,
            experiment_s: 180.0,
            cycle_s: 360.0,
            initial_soc: 1.0,
            reserve_soc: 0.1,
            faults: FaultRates::default(),
            cycle: CycleSettings::default(),
            trace_every_s: 30.0,
            seed: 1,
        }
    }
}

/// Why an operator stepped in.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Intervention {
    /// Simulated time (s from the operation's start).
    pub at_s: f64,
    /// The robot (fleet index) or, for a pad, `None`.
    pub robot: Option<usize>,
    pub pad: Option<usize>,
    pub reason: String,
}

/// One robot over the operation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotReport {
    pub id: RobotId,
    /// Experiments it took part in.
    pub experiments: u32,
    /// Charge cycles: experiments after which it docked and charged.
    pub charge_cycles: u32,
    /// Experiments after which it was out of rotation.
    pub failures: u32,
    /// Fraction of the time it was ready: in rotation (on its pad or in an
    /// experiment), not waiting for an operator.
    pub availability: f64,
    /// Lowest state of charge it reached.
    pub min_soc: f64,
}

/// What an operation did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OperateReport {
    pub duration_s: f64,
    /// Cycles started (experiments run plus skipped ones).
    pub cycles: u32,
    pub experiments: u32,
    /// Cycles with too few robots ready (charged, in rotation).
    pub skipped: u32,
    /// Robot-experiments that ended docked and charging, over all that ran.
    pub success_rate: f64,
    /// Mean of the robots' availability.
    pub availability: f64,
    /// State of charge a robot needed to be chosen for an experiment.
    pub required_soc: f64,
    /// Damage over every cycle (J).
    pub damage_j: f64,
    pub robots: Vec<RobotReport>,
    pub interventions: Vec<Intervention>,
    /// Simulated time (s) and every robot's state of charge.
    pub trace: Vec<(f64, Vec<f64>)>,
}

/// Pads the arena's charger slots give ([`pads`]).
pub const MAX_PADS: usize = 2 * PAD_COLUMNS;

/// Columns of pads: the testbed's 11 slot columns less one, so that no
/// column stands in a corner.
pub const PAD_COLUMNS: usize = crate::slots::COLUMNS - 1;

/// The pads of a fleet of `n` (at most [`MAX_PADS`]), in slot order (pad
/// `2 k + r` in column `k`, row `r`: 0 bottom, facing up; 1 top, facing
/// down): the testbed's charger slots set in from the walls by `inset_m`
/// (a pad's centre from the wall behind it), at the slots' spacing, but
/// [`PAD_COLUMNS`] columns centred in the arena: the corner columns are
/// left out on both sides, since a corner pad's pre-dock pose lies where
/// the boundary certificate has (nearly) no room left (a robot reaches it
/// heading sideways, its projection point ahead of it), and robots did not
/// reach it.
#[must_use]
pub fn pads(boundary: [f64; 4], n: usize, inset_m: f64) -> Vec<Charger> {
    // Pad `p` lies halfway between slots `p` and `p + 2` (the next column).
    let slots = slot_chargers(boundary, 2.0 * inset_m, crate::slots::SLOTS);
    slots
        .iter()
        .zip(&slots[2..])
        .take(n)
        .map(|(slot, next)| Charger {
            position: [
                0.5 * (slot.position[0] + next.position[0]),
                slot.position[1],
            ],
            ..*slot
        })
        .collect()
}

/// How far a pad's centre must be from the wall for `experiment`'s robots
/// to reach it under the barrier certificates that drive them between
/// experiments (the testbed's own, [`SafetyStage::testbed`]): the boundary
/// certificate keeps a centre `D_s / 2` off a wall, so pads against the
/// wall (the testbed simulator's slots, 0.055 m) cannot be reached; 0.015 m
/// more than that, and at least 0.09 m.
#[must_use]
pub fn pad_inset_m(experiment: &Scene) -> f64 {
    let half_ds = SafetyStage::testbed(experiment, &experiment.model)
        .ok()
        .and_then(|s| s.effective().map(|e| 0.5 * e.safety_distance_m))
        .unwrap_or(0.0);
    (half_ds + 0.015).max(0.09)
}

/// Runs the operation: `experiment` (its robots: how many take part and
/// where they start) with the controller `controller(seed)` builds for each
/// cycle. `sink` sees every step of every cycle.
///
/// # Errors
/// A cycle's scene does not make a twin, or there are more robots in the
/// experiment than in the fleet, or fewer pads than robots.
pub fn operate(
    experiment: &Scene,
    controller: &mut dyn FnMut(u64) -> Result<Box<dyn Controller>, TwinError>,
    settings: &OperateSettings,
    sink: &mut dyn FnMut(&StepRecord),
) -> Result<OperateReport, OperateError> {
    let k = experiment.robots.len();
    let n = settings.robots;
    if k == 0 || k > n {
        return Err(OperateError::Robots {
            experiment: k,
            fleet: n,
        });
    }
    if settings.chargers < n || settings.chargers > MAX_PADS {
        return Err(OperateError::Pads {
            pads: settings.chargers,
            robots: n,
        });
    }
    let model = experiment.model.clone();
    let mut fleet = Fleet::on_pads(
        n,
        pads(
            experiment.arena.boundary,
            settings.chargers,
            pad_inset_m(experiment),
        ),
        &model,
        settings.initial_soc,
        RobotKind::Virtual,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let dt = experiment.dt_s;
    let experiment_steps = (settings.experiment_s / dt).round() as u64;
    // What a cycle drives at most when it goes as planned: the drive-in,
    // the experiment and one docking round, at top speed throughout.
    let cycle_drive_s =
        settings.cycle.drive_in_limit_s + settings.experiment_s + settings.cycle.dock_limit_s;
    let budget = EnergyBudget::new(
        &fleet.batteries,
        model.max_speed_mps,
        cycle_drive_s,
        settings.reserve_soc,
    );

    let mut t = 0.0;
    let mut report = Tally::new(n);
    let mut trace = Trace::new(settings.trace_every_s);
    trace.sample(0.0, &fleet);
    let mut cycle = 0u32;
    let mut events: Vec<PowerEvent> = Vec::new();
    while t + 1e-9 < settings.duration_s {
        cycle += 1;
        // The operator puts things right at the cycle's start.
        for p in 0..fleet.pad_out_of_service.len() {
            if fleet.pad_out_of_service[p] {
                fleet.pad_out_of_service[p] = false;
                fleet.batteries.set_pad_faulty(p, false);
                report.interventions.push(Intervention {
                    at_s: t,
                    robot: None,
                    pad: Some(p),
                    reason: "the pad failed (\"charging failed\"): repaired".into(),
                });
            }
        }
        for i in 0..n {
            if let Service::Out { reason, since_s } = fleet.robots[i].service {
                let pad = fleet.free_pads()[0];
                fleet.robots[i].pose = fleet.pads()[pad].pose();
                fleet.robots[i].service = Service::OnPad { pad };
                report.out_s[i] += t - since_s;
                report.interventions.push(Intervention {
                    at_s: t,
                    robot: Some(i),
                    pad: Some(pad),
                    reason: format!("{}: put back on pad {pad}", reason.text()),
                });
            }
        }
        let candidates: Vec<(usize, f64)> = (0..n)
            .filter(|&i| fleet.in_service(i))
            .map(|i| (i, fleet.soc(i)))
            .collect();
        let cycle_start = t;
        let mut elapsed = 0.0;
        if let Some(chosen) = choose(&candidates, k, &budget) {
            let faults = CycleFaults {
                freeze_after_s: (0..k)
                    .map(|_| {
                        (rng.random::<f64>() < settings.faults.freeze)
                            .then(|| rng.random::<f64>() * settings.experiment_s)
                    })
                    .collect(),
                miss: (0..k)
                    .map(|_| rng.random::<f64>() < settings.faults.miss)
                    .collect(),
                pad_fails: (0..k)
                    .map(|_| rng.random::<f64>() < settings.faults.pad)
                    .collect(),
            };
            let seed = settings.seed ^ (u64::from(cycle) << 20);
            let cycle_settings = CycleSettings {
                trace_every_s: settings.trace_every_s,
                ..settings.cycle
            };
            let resting: Vec<usize> = (0..n)
                .filter(|i| !chosen.contains(i) && fleet.in_service(*i))
                .collect();
            let (outcome, _) = run_cycle(
                &mut fleet,
                experiment,
                controller(seed)?,
                &chosen,
                experiment_steps,
                &faults,
                &cycle_settings,
                seed,
                None,
                sink,
            )?;
            elapsed = outcome.duration_s;
            // The cycle's clock starts at zero: out-of-rotation times on
            // the operation's.
            for &i in &chosen {
                if let Service::Out { since_s, .. } = &mut fleet.robots[i].service {
                    *since_s += cycle_start;
                }
            }
            // The robots resting meanwhile charged on their pads; the trace
            // takes the cycle's samples of the chosen robots and theirs.
            let mut last = 0.0;
            for (at, soc) in &outcome.samples {
                for &i in &resting {
                    fleet.idle(i, at - last, &mut events);
                }
                last = *at;
                let mut all: Vec<f64> = (0..n).map(|i| fleet.soc(i)).collect();
                for (j, &i) in chosen.iter().enumerate() {
                    all[i] = soc[j];
                }
                trace.push(cycle_start + at, all);
            }
            for &i in &resting {
                fleet.idle(i, elapsed - last, &mut events);
            }
            report.experiments += 1;
            report.damage_j += outcome.damage_j;
            for r in &outcome.robots {
                report.robots[r.robot].experiments += 1;
                match r.outcome {
                    RobotOutcome::Docked { .. } => report.robots[r.robot].charge_cycles += 1,
                    RobotOutcome::Out { .. } => report.robots[r.robot].failures += 1,
                }
            }
        } else {
            report.skipped += 1;
        }
        // Charging until the next cycle (the rest of this one).
        let rest = (settings.cycle_s - elapsed)
            .min(settings.duration_s - (cycle_start + elapsed))
            .max(0.0);
        let mut done = 0.0;
        while done + 1e-9 < rest {
            let step = settings.trace_every_s.min(rest - done);
            for i in 0..n {
                fleet.idle(i, step, &mut events);
            }
            done += step;
            trace.push(
                cycle_start + elapsed + done,
                (0..n).map(|i| fleet.soc(i)).collect(),
            );
        }
        t = cycle_start + elapsed + rest;
    }
    for i in 0..n {
        if let Service::Out { since_s, .. } = fleet.robots[i].service {
            report.out_s[i] += t - since_s;
        }
    }
    let mut out = report.finish(&fleet, t, cycle, trace);
    out.required_soc = budget.required_soc();
    Ok(out)
}

/// Why an operation cannot run.
#[derive(Debug, thiserror::Error)]
pub enum OperateError {
    #[error(
        "the experiment has {experiment} robots; the fleet has {fleet} (it needs 1 to {fleet})"
    )]
    Robots { experiment: usize, fleet: usize },
    #[error(
        "{pads} chargers for {robots} robots: every robot lives on a pad, and the arena has {MAX_PADS} reachable slots"
    )]
    Pads { pads: usize, robots: usize },
    #[error(transparent)]
    Twin(#[from] TwinError),
}

/// The counts an operation keeps.
struct Tally {
    robots: Vec<RobotReport>,
    out_s: Vec<f64>,
    interventions: Vec<Intervention>,
    experiments: u32,
    skipped: u32,
    damage_j: f64,
}

impl Tally {
    fn new(n: usize) -> Self {
        Self {
            robots: (0..n)
                .map(|i| RobotReport {
                    id: RobotId(i as u32),
                    experiments: 0,
                    charge_cycles: 0,
                    failures: 0,
                    availability: 1.0,
                    min_soc: 1.0,
                })
                .collect(),
            out_s: vec![0.0; n],
            interventions: Vec::new(),
            experiments: 0,
            skipped: 0,
            damage_j: 0.0,
        }
    }

    fn finish(
        mut self,
        fleet: &Fleet,
        duration_s: f64,
        cycles: u32,
        trace: Trace,
    ) -> OperateReport {
        for (i, r) in self.robots.iter_mut().enumerate() {
            r.id = fleet.robots[i].id;
            r.availability = if duration_s > 0.0 {
                1.0 - self.out_s[i] / duration_s
            } else {
                1.0
            };
            r.min_soc = trace.min_of(i);
        }
        let (ok, all) = self.robots.iter().fold((0, 0), |(ok, all), r| {
            (ok + r.charge_cycles, all + r.experiments)
        });
        let n = self.robots.len().max(1) as f64;
        OperateReport {
            duration_s,
            cycles,
            experiments: self.experiments,
            skipped: self.skipped,
            success_rate: if all == 0 {
                1.0
            } else {
                f64::from(ok) / f64::from(all)
            },
            availability: self.robots.iter().map(|r| r.availability).sum::<f64>() / n,
            required_soc: 0.0,
            damage_j: self.damage_j,
            robots: self.robots,
            interventions: self.interventions,
            trace: trace.samples,
        }
    }
}

/// The battery trace: samples at least `every_s` apart.
struct Trace {
    every_s: f64,
    samples: Vec<(f64, Vec<f64>)>,
}

impl Trace {
    fn new(every_s: f64) -> Self {
        Self {
            every_s,
            samples: Vec::new(),
        }
    }

    fn sample(&mut self, t: f64, fleet: &Fleet) {
        let soc = (0..fleet.robots.len()).map(|i| fleet.soc(i)).collect();
        self.samples.push((t, soc));
    }

    fn push(&mut self, t: f64, soc: Vec<f64>) {
        let due = self
            .samples
            .last()
            .is_none_or(|(last, _)| t - last >= self.every_s - 1e-6);
        if due {
            self.samples.push((t, soc));
        }
    }

    fn min_of(&self, i: usize) -> f64 {
        self.samples.iter().map(|(_, s)| s[i]).fold(1.0, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn the_pads_are_the_slots_off_the_walls() {
        let p = pads([-1.6, 1.6, -1.0, 1.0], 3, 0.09);
        assert_eq!(p.len(), 3);
        for c in &p {
            assert!(c.position[0].abs() < 1.6 - 0.08 && c.position[1].abs() < 1.0 - 0.08);
        }
        // All of them: the slots' spacing, no corner column, symmetric.
        let all = pads([-1.6, 1.6, -1.0, 1.0], 30, 0.09);
        assert_eq!(all.len(), MAX_PADS);
        let spacing = (3.2 - 0.18) / 10.0;
        let slots = crate::slots::charger_slots([-1.6, 1.6, -1.0, 1.0], 0.18);
        assert!((slots[2][0] - slots[0][0] - spacing).abs() < 1e-12);
        for (i, c) in all.iter().enumerate() {
            let mirror = &all[MAX_PADS - 1 - i];
            assert!((c.position[0] + mirror.position[0]).abs() < 1e-12);
            assert!((c.position[1] + mirror.position[1]).abs() < 1e-12);
            // Half a spacing in from the corner slots.
            assert!(
                c.position[0].abs() <= 1.6 - 0.09 - 0.5 * spacing + 1e-12,
                "{c:?}"
            );
            if i >= 2 {
                assert!((c.position[0] - all[i - 2].position[0] - spacing).abs() < 1e-12);
            }
            let facing_up = i % 2 == 0;
            assert_eq!(
                c.heading_rad,
                if facing_up { FRAC_PI_2 } else { -FRAC_PI_2 }
            );
            assert!((c.position[1].abs() - 0.91).abs() < 1e-12);
        }
    }

    #[test]
    fn the_trace_keeps_its_spacing() {
        let mut t = Trace::new(30.0);
        t.push(0.0, vec![1.0]);
        t.push(10.0, vec![0.9]);
        t.push(30.0, vec![0.8]);
        assert_eq!(t.samples.len(), 2);
        assert!((t.min_of(0) - 0.8).abs() < 1e-12);
    }
}
