//! Batteries of virtual robots: the GRITSBot firmware's own cell, charger
//! and monitor (`firmware::battery`, the code the emulated robots run), not
//! a copy of it, drained by the motors and charged on the scene's pads.
//!
//! Each step (in the actuate stage) robot `i`'s cell advances by `dt` with
//! - the load of its electronics and motors: the firmware's load model
//!   ([`firmware::battery::load`]) at the wheel speeds of the command its
//!   motors executed (`applied`), in rev/s through the model's wheel radius
//!   and base length; a wheel turning slower than the stepper's slowest step
//!   rate draws nothing (its driver is off);
//! - wireless power iff its receiver coil, at its centre, lies within a
//!   pad's alignment tolerance at the step's start (a faulty pad makes the
//!   charger report a fault: "charging failed").
//!
//! The firmware's [`BatteryMonitor`] turns the readings into the robot's own
//! status texts ("charging", "charged", "charging failed", "battery
//! warning"). A flat cell cuts the robot off: from then on its motors do
//! nothing ([`BatteryState::cut_off`]) until power comes in again.
//!
//! [`LipoModel::step`] solves the cell's equations exactly over any step, so
//! [`Batteries::idle`] advances a robot that sits still (on a pad or not)
//! over minutes in one call with the same result as stepping it.

pub use firmware::battery::model::CUTOFF_VOLTS;
use firmware::battery::model::{INTERNAL_RESISTANCE_OHMS, soc_from_ocv};
use firmware::battery::{BatteryEvent, BatteryMonitor, LipoModel, load};
use firmware::hal::ChargerStatus;
use firmware::motor::{WheelRps, stepper};
use firmware::time::Duration;
use serde::Serialize;

use crate::model::RobotModel;

/// Capacity of a robot's cell (mAh): the firmware model's.
pub const CAPACITY_MAH: f32 = firmware::battery::model::CAPACITY_MAH;
use crate::scene::{Charger, Scene};

/// What the robot's charger is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChargerState {
    /// No wireless power coming in.
    #[default]
    Unplugged,
    /// On a pad, charging.
    Charging,
    /// On a pad, full.
    Charged,
    /// On a pad, but the charger reports a fault ("charging failed").
    Fault,
}

/// The firmware's charger status pins, as the twin names them.
impl From<ChargerStatus> for ChargerState {
    fn from(s: ChargerStatus) -> Self {
        match s {
            ChargerStatus::Unplugged => Self::Unplugged,
            ChargerStatus::Charging => Self::Charging,
            ChargerStatus::Charged => Self::Charged,
            ChargerStatus::Fault => Self::Fault,
        }
    }
}

impl ChargerState {
    /// The name in logs and reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Unplugged => "unplugged",
            Self::Charging => "charging",
            Self::Charged => "charged",
            Self::Fault => "fault",
        }
    }

    /// Whether wireless power comes in (charging, charged or faulty).
    #[must_use]
    pub fn on_pad(self) -> bool {
        self != Self::Unplugged
    }
}

/// One robot's battery at the end of a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct BatteryState {
    /// State of charge in [0, 1] (physical robots: estimated from the
    /// voltage they report).
    pub soc: f64,
    /// Terminal voltage (V).
    pub voltage_v: f64,
    /// Battery current (A): positive discharging, negative charging.
    pub current_a: f64,
    /// The charger's state.
    pub charger: ChargerState,
    /// The cell is flat and the robot cut off: its motors do nothing.
    pub cut_off: bool,
    /// The state comes from the robot's own reports (a physical robot's
    /// heartbeats and status messages), not from the model.
    pub reported: bool,
}

/// What a robot's battery reported during a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PowerEventKind {
    /// Status "charging": it started charging on a pad.
    Charging,
    /// Status "charged": the charge completed.
    Charged,
    /// Status "charging failed": the charger reported a fault.
    ChargingFailed,
    /// Status "battery warning": below 3.5 V.
    Warning,
    /// The cell went flat: the robot is cut off.
    CutOff,
    /// Power came back to a cut-off robot: it runs again.
    Revived,
}

impl PowerEventKind {
    /// The robot's status text (the firmware's words), or the twin's own
    /// for cut-off and revival.
    #[must_use]
    pub fn text(self) -> &'static str {
        match self {
            Self::Charging => "charging",
            Self::Charged => "charged",
            Self::ChargingFailed => "charging failed",
            Self::Warning => "battery warning",
            Self::CutOff => "cut off",
            Self::Revived => "revived",
        }
    }
}

/// A power event of one robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerEvent {
    /// Robot index (scene order).
    pub robot: usize,
    pub kind: PowerEventKind,
    /// Terminal voltage when it happened (V).
    pub voltage_v: f64,
}

/// One robot's cell with its firmware monitor: what a robot carries from
/// one run (or phase) to the next.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    model: LipoModel,
    monitor: BatteryMonitor,
    cut_off: bool,
}

impl Cell {
    /// A fresh cell at state of charge `soc`, off any pad.
    #[must_use]
    pub fn new(soc: f64) -> Self {
        Self {
            model: LipoModel::new(soc as f32),
            monitor: BatteryMonitor::default(),
            cut_off: soc <= 0.0,
        }
    }

    /// State of charge in [0, 1].
    #[must_use]
    pub fn soc(&self) -> f64 {
        f64::from(self.model.soc())
    }

    /// Whether the cell is flat and the robot cut off.
    #[must_use]
    pub fn is_cut_off(&self) -> bool {
        self.cut_off
    }

    /// The charger's state.
    #[must_use]
    pub fn charger(&self) -> ChargerState {
        ChargerState::from(self.model.charger())
    }
}

/// The batteries of a run's robots and the scene's pads.
pub struct Batteries {
    cells: Vec<Cell>,
    pads: Vec<Charger>,
    wheel_radius_m: f64,
    base_length_m: f64,
    /// Simulated time up to which the cells have been advanced, in whole
    /// microseconds (steps are cut at rounded step boundaries, so no time
    /// is lost to rounding over long runs).
    now_us: u64,
}

impl Batteries {
    /// The batteries of `scene`'s robots at their initial states of charge
    /// (`None` when the scene turns batteries off).
    #[must_use]
    pub fn new(scene: &Scene, model: &RobotModel) -> Option<Self> {
        if !scene.battery.enabled {
            return None;
        }
        let cells = scene.robots.iter().map(|r| Cell::new(r.soc)).collect();
        Some(Self::with_cells(cells, scene.chargers.clone(), model))
    }

    /// Batteries of robots with these `cells` (of any history), on `pads`.
    #[must_use]
    pub fn with_cells(cells: Vec<Cell>, pads: Vec<Charger>, model: &RobotModel) -> Self {
        Self {
            cells,
            pads,
            wheel_radius_m: model.wheel_radius_m,
            base_length_m: model.base_length_m,
            now_us: 0,
        }
    }

    /// Number of robots.
    #[must_use]
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether there are no robots.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Robot `i`'s cell (to carry it into another run).
    #[must_use]
    pub fn cell(&self, i: usize) -> &Cell {
        &self.cells[i]
    }

    /// Replaces robot `i`'s cell (one carried over from another run).
    pub fn set_cell(&mut self, i: usize, cell: Cell) {
        self.cells[i] = cell;
    }

    /// The pads.
    #[must_use]
    pub fn pads(&self) -> &[Charger] {
        &self.pads
    }

    /// Marks pad `k` faulty (or repaired) from now on.
    pub fn set_pad_faulty(&mut self, k: usize, faulty: bool) {
        if let Some(p) = self.pads.get_mut(k) {
            p.faulty = faulty;
        }
    }

    /// The pad a robot centred at `p` couples with, if any.
    #[must_use]
    pub fn pad_under(&self, p: [f64; 2]) -> Option<usize> {
        self.pads.iter().position(|c| c.couples(p))
    }

    /// Whether robot `i` is cut off.
    #[must_use]
    pub fn is_cut_off(&self, i: usize) -> bool {
        self.cells[i].cut_off
    }

    /// Robot `i`'s state of charge.
    #[must_use]
    pub fn soc(&self, i: usize) -> f64 {
        f64::from(self.cells[i].model.soc())
    }

    /// The current (A) robot `i` draws commanded with `[v_mps, omega_radps]`.
    #[must_use]
    pub fn load_amps(&self, command: [f64; 2]) -> f64 {
        let (v, w) = (command[0], command[1]);
        let (r, l) = (self.wheel_radius_m, self.base_length_m);
        let rps = |radps: f64| {
            let rps = (radps / std::f64::consts::TAU) as f32;
            if rps.abs() < stepper::min_rps() || !rps.is_finite() {
                0.0
            } else {
                rps
            }
        };
        let wheels = WheelRps {
            left: rps((2.0 * v - l * w) / (2.0 * r)),
            right: rps((2.0 * v + l * w) / (2.0 * r)),
        };
        f64::from(load::robot_load_amps(wheels, false))
    }

    /// Advances every simulated cell to `until_s` (the end of a step):
    /// robot `i` at `poses[i]` (its pose at the step's start) drove
    /// `applied[i]`. Robots with `skip[i]` (physical ones) are left alone.
    /// Writes every robot's state into `out` and the step's events into
    /// `events`.
    pub fn step(
        &mut self,
        until_s: f64,
        poses: &[[f64; 3]],
        applied: &[[f64; 2]],
        skip: &[bool],
        out: &mut Vec<BatteryState>,
        events: &mut Vec<PowerEvent>,
    ) {
        let end_us = (until_s * 1e6).round().max(0.0) as u64;
        let dt = Duration::from_micros(end_us.saturating_sub(self.now_us));
        self.now_us = end_us;
        out.resize(self.cells.len(), BatteryState::default());
        for i in 0..self.cells.len() {
            if skip.get(i).copied().unwrap_or(false) {
                continue;
            }
            let p = poses[i];
            let pad = self.pad_under([p[0], p[1]]);
            let load = if self.cells[i].cut_off {
                0.0
            } else {
                self.load_amps(applied[i])
            };
            let faulty = pad.is_some_and(|k| self.pads[k].faulty);
            out[i] = self.advance(i, dt, load, pad.is_some(), faulty, events);
        }
    }

    /// Advances robot `i`, standing still (its electronics on, motors off)
    /// at `pose`, by `dt_s` seconds in one exact step; returns its state.
    /// For robots that wait on (or off) a pad between experiments.
    pub fn idle(
        &mut self,
        i: usize,
        dt_s: f64,
        pose: [f64; 3],
        events: &mut Vec<PowerEvent>,
    ) -> BatteryState {
        let pad = self.pad_under([pose[0], pose[1]]);
        let faulty = pad.is_some_and(|k| self.pads[k].faulty);
        let load = if self.cells[i].cut_off {
            0.0
        } else {
            self.load_amps([0.0, 0.0])
        };
        let dt = Duration::from_micros((dt_s * 1e6).round().max(0.0) as u64);
        self.advance(i, dt, load, pad.is_some(), faulty, events)
    }

    /// Moves the batteries' clock to `time_s` without advancing any cell
    /// (after robots were advanced with [`idle`](Self::idle)).
    pub fn set_time(&mut self, time_s: f64) {
        self.now_us = (time_s * 1e6).round().max(0.0) as u64;
    }

    /// Robot `i`'s state now.
    #[must_use]
    pub fn state(&self, i: usize) -> BatteryState {
        let c = &self.cells[i];
        BatteryState {
            soc: f64::from(c.model.soc()),
            voltage_v: f64::from(c.model.terminal_volts()),
            current_a: f64::from(c.model.current_amps()),
            charger: ChargerState::from(c.model.charger()),
            cut_off: c.cut_off,
            reported: false,
        }
    }

    fn advance(
        &mut self,
        i: usize,
        dt: Duration,
        load_amps: f64,
        powered: bool,
        faulty: bool,
        events: &mut Vec<PowerEvent>,
    ) -> BatteryState {
        let c = &mut self.cells[i];
        c.model.set_fault(faulty);
        c.model.step(dt, load_amps as f32, powered);
        let reading = c.model.reading(load_amps as f32);
        let volts = f64::from(reading.v_bat_volts);
        for e in c.monitor.update(reading) {
            let kind = match e {
                BatteryEvent::Charging => PowerEventKind::Charging,
                BatteryEvent::Charged => PowerEventKind::Charged,
                BatteryEvent::ChargingFailed => PowerEventKind::ChargingFailed,
                BatteryEvent::Warning(_) => PowerEventKind::Warning,
            };
            events.push(PowerEvent {
                robot: i,
                kind,
                voltage_v: volts,
            });
        }
        let depleted = c.model.is_depleted();
        if depleted != c.cut_off {
            c.cut_off = depleted;
            events.push(PowerEvent {
                robot: i,
                kind: if depleted {
                    PowerEventKind::CutOff
                } else {
                    PowerEventKind::Revived
                },
                voltage_v: volts,
            });
        }
        self.state(i)
    }
}

/// A physical robot's battery as its own reports give it: the newest
/// heartbeat's voltage and current, and the charger state of its newest
/// status message (or the heartbeat's `charging` flag).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReportedPower {
    /// `vBat` (V).
    pub voltage_v: f64,
    /// `iBat` (A): positive discharging.
    pub current_a: f64,
    /// What its charger does.
    pub charger: ChargerState,
}

impl ReportedPower {
    /// The state the twin records for it: the state of charge estimated
    /// from the rest voltage `vBat + iBat R` with the firmware's own
    /// voltage curve.
    #[must_use]
    pub fn state(&self) -> BatteryState {
        let rest = self.voltage_v + self.current_a * f64::from(INTERNAL_RESISTANCE_OHMS);
        BatteryState {
            soc: f64::from(soc_from_ocv(rest as f32)),
            voltage_v: self.voltage_v,
            current_a: self.current_a,
            charger: self.charger,
            cut_off: false,
            reported: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> Scene {
        Scene::parse(text, "battery.toml").unwrap_or_else(|e| panic!("{e}"))
    }

    const BASE: &str = r#"
duration_s = 10.0
[[robots]]
id = 0
pose = [0.0, 0.0, 0.0]
soc = 0.5
[[chargers]]
position = [0.0, 0.0]
[controller.constant]
commands = [[0.0, 0.0]]
"#;

    #[test]
    fn load_follows_the_wheels() {
        let s = scene(BASE);
        let b = Batteries::new(&s, &s.model).unwrap();
        // Standing still: the electronics only.
        assert!((b.load_amps([0.0, 0.0]) - 0.12).abs() < 1e-6);
        // GRITSBot X at 0.2 m/s: 12.5 rad/s = 1.99 rps per wheel:
        // 0.12 + 2 (0.2 + 0.01 x 1.99) = 0.5598 A.
        let want = 0.12 + 2.0 * (0.2 + 0.01 * 0.2 / 0.016 / std::f64::consts::TAU);
        assert!((b.load_amps([0.2, 0.0]) - want).abs() < 1e-6);
        // Turning in place drives both wheels too.
        assert!(b.load_amps([0.0, 1.0]) > 0.5);
    }

    #[test]
    fn a_robot_on_a_pad_charges_and_reports_it() {
        let s = scene(BASE);
        let mut b = Batteries::new(&s, &s.model).unwrap();
        let (mut out, mut events) = (Vec::new(), Vec::new());
        b.step(
            1.0,
            &[[0.005, 0.0, 0.0]],
            &[[0.0, 0.0]],
            &[false],
            &mut out,
            &mut events,
        );
        assert_eq!(out[0].charger, ChargerState::Charging);
        assert!(out[0].current_a < 0.0 && out[0].soc > 0.5);
        assert_eq!(events[0].kind, PowerEventKind::Charging);
        assert_eq!(events[0].kind.text(), "charging");
    }

    #[test]
    fn a_faulty_pad_fails_as_the_firmware_reports() {
        let s = scene(&BASE.replace(
            "position = [0.0, 0.0]",
            "position = [0.0, 0.0]\nfaulty = true",
        ));
        let mut b = Batteries::new(&s, &s.model).unwrap();
        let mut events = Vec::new();
        let st = b.idle(0, 60.0, [0.0, 0.0, 0.0], &mut events);
        assert_eq!(st.charger, ChargerState::Fault);
        assert_eq!(events[0].kind.text(), "charging failed");
        assert!((st.soc - 0.5).abs() < 1e-6, "a fault charges nothing");
    }

    #[test]
    fn reported_power_estimates_the_state_of_charge() {
        let p = ReportedPower {
            voltage_v: 3.80 - 0.6 * 0.15,
            current_a: 0.6,
            charger: ChargerState::Unplugged,
        };
        assert!((p.state().soc - 0.5).abs() < 1e-3);
    }
}
