//! A 400 mAh single-cell LiPo with a CC/CV wireless charger.
//!
//! State of charge `soc` in [0, 1] is coulomb-counted: `d soc / dt = -i / Q` with
//! `Q = 400 mAh`. The open-circuit voltage follows a typical LiPo curve (table below)
//! and the terminal voltage is `ocv - i R` with `R = 0.15 ohm`.
//!
//! Charging is constant current (`I_CC = 0.6 A`) up to `soc = 0.85`, then constant
//! voltage with the current tapering as `I_CC (1 - soc) / 0.15`, ending when it falls
//! below 0.1 A: from empty that takes about 34 + 11 = 45 minutes. With the load model
//! in [`super::load`], driving at the default 4 rps draws 0.6 A: 40 minutes per charge.
//! While power comes in, the charger also feeds the robot, so the load does not drain
//! the battery. A charge that has not ended after 90 minutes, or an injected fault,
//! reports [`ChargerStatus::Fault`] until the robot leaves the charger.
//!
//! # Exact steps
//! [`LipoModel::step`] solves the model's equations over the step exactly for a load
//! and a charger presence held constant during it, whatever its length:
//!
//! ```text
//! discharging:  soc(t) = soc(0) - i t / Q                          (linear)
//! CC charging:  soc(t) = soc(0) + I_CC t / Q          until soc = 0.85
//! CV charging:  1 - soc(t) = (1 - soc(t_0)) exp(-(t - t_0) / tau),  tau = 0.15 Q / I_CC = 6 min
//! ```
//!
//! with the charge ending (`Charged`) at the moment the taper current reaches
//! 0.1 A (`1 - soc = 0.025`) and failing at the moment the charge timer runs out.
//! So one step of a minute and 1800 steps of 1/30 s end in the same state (up to
//! single-precision rounding): a host simulation may step a robot that sits still in
//! one go, and a robot stepped at 200 Hz or 30 Hz follows the same curve.

use crate::hal::{BatteryReading, ChargerStatus};
use crate::time::Duration;

/// Capacity in milliampere-hours.
pub const CAPACITY_MAH: f32 = 400.0;
/// Internal resistance in ohms.
pub const INTERNAL_RESISTANCE_OHMS: f32 = 0.15;
/// Constant-current charge rate in amperes.
pub const CHARGE_CURRENT_AMPS: f32 = 0.6;
/// State of charge where the charger switches from constant current to constant voltage.
pub const CV_START_SOC: f32 = 0.85;
/// The charge ends when the tapering current falls below this, in amperes.
pub const CHARGE_TERMINATION_AMPS: f32 = 0.1;
/// The charger's safety timer: a charge still running after this has failed.
pub const CHARGE_TIMEOUT: Duration = Duration::from_secs(90 * 60);
/// Terminal voltage once the protection circuit has cut the empty cell off, in volts.
pub const CUTOFF_VOLTS: f32 = 3.0;
/// Boost converter output with no load, in volts.
pub const BOOST_NOMINAL_VOLTS: f32 = 5.0;
/// Capacity in ampere-seconds (coulombs).
pub const CAPACITY_AMP_SECS: f32 = CAPACITY_MAH * 3.6;
/// Time constant of the constant-voltage taper, in seconds: `1 - soc` decays as
/// `exp(-t / tau)` with `tau = (1 - CV_START_SOC) Q / I_CC`.
pub const CV_TAU_SECS: f32 = (1.0 - CV_START_SOC) * CAPACITY_AMP_SECS / CHARGE_CURRENT_AMPS;
/// `1 - soc` at which the taper current reaches [`CHARGE_TERMINATION_AMPS`] and the
/// charge ends.
pub const TERMINATION_DEFICIT: f32 =
    (1.0 - CV_START_SOC) * CHARGE_TERMINATION_AMPS / CHARGE_CURRENT_AMPS;

/// Open-circuit voltage against state of charge (piecewise linear).
const OCV_TABLE: [(f32, f32); 9] = [
    (0.00, 3.30),
    (0.03, 3.50),
    (0.08, 3.62),
    (0.15, 3.68),
    (0.30, 3.74),
    (0.50, 3.80),
    (0.70, 3.90),
    (0.85, 4.02),
    (1.00, 4.20),
];

/// The cell and its charger.
#[derive(Clone, Debug, PartialEq)]
pub struct LipoModel {
    soc: f32,
    current_amps: f32,
    charger: ChargerStatus,
    charge_elapsed: Duration,
    fault_injected: bool,
}

impl LipoModel {
    /// A cell at state of charge `soc` (clamped to [0, 1]; NaN reads as empty).
    pub fn new(soc: f32) -> Self {
        Self {
            soc: if soc.is_nan() {
                0.0
            } else {
                soc.clamp(0.0, 1.0)
            },
            current_amps: 0.0,
            charger: ChargerStatus::Unplugged,
            charge_elapsed: Duration::ZERO,
            fault_injected: false,
        }
    }

    /// State of charge in [0, 1].
    pub fn soc(&self) -> f32 {
        self.soc
    }

    /// Whether the cell is flat and cut off (the robot has no power).
    pub fn is_depleted(&self) -> bool {
        self.soc <= 0.0 && self.charger == ChargerStatus::Unplugged
    }

    /// The charger's state.
    pub fn charger(&self) -> ChargerStatus {
        self.charger
    }

    /// Battery current in amperes: positive discharging, negative charging.
    pub fn current_amps(&self) -> f32 {
        self.current_amps
    }

    /// Open-circuit voltage in volts.
    pub fn open_circuit_volts(&self) -> f32 {
        ocv_volts(self.soc)
    }

    /// Terminal voltage in volts, under the last step's current.
    pub fn terminal_volts(&self) -> f32 {
        if self.soc <= 0.0 && self.current_amps >= 0.0 {
            return CUTOFF_VOLTS;
        }
        self.open_circuit_volts() - self.current_amps * INTERNAL_RESISTANCE_OHMS
    }

    /// Makes the charger report a fault whenever power comes in (until cleared).
    pub fn set_fault(&mut self, fault: bool) {
        self.fault_injected = fault;
    }

    /// Advances the cell by `dt` with the robot drawing `load_amps` and wireless power
    /// present or not, both held during the step: the exact solution of the model
    /// over `dt` (see the module docs), so any step length gives the same curve.
    pub fn step(&mut self, dt: Duration, load_amps: f32, charger_present: bool) {
        let dt_s = dt.as_secs_f32();
        let load_amps = if load_amps.is_finite() {
            load_amps.max(0.0)
        } else {
            0.0
        };
        if !charger_present {
            self.charger = ChargerStatus::Unplugged;
            self.charge_elapsed = Duration::ZERO;
            self.current_amps = if self.soc > 0.0 { load_amps } else { 0.0 };
            self.soc = (self.soc - self.current_amps * dt_s / CAPACITY_AMP_SECS).max(0.0);
            return;
        }
        // Power comes in: the charger feeds the robot and (maybe) the cell.
        if self.charger == ChargerStatus::Unplugged {
            self.charger = ChargerStatus::Charging;
            self.charge_elapsed = Duration::ZERO;
        }
        if self.fault_injected {
            self.charger = ChargerStatus::Fault;
        }
        if self.charger != ChargerStatus::Charging {
            self.current_amps = 0.0;
            return;
        }
        if charge_current_amps(self.soc) < CHARGE_TERMINATION_AMPS {
            self.charger = ChargerStatus::Charged;
            self.current_amps = 0.0;
            return;
        }
        let to_full_s = charge_time_to_full_secs(self.soc);
        let to_timeout_s = CHARGE_TIMEOUT.as_secs_f32() - self.charge_elapsed.as_secs_f32();
        if to_full_s <= dt_s && to_full_s <= to_timeout_s {
            self.soc = 1.0 - TERMINATION_DEFICIT;
            self.charge_elapsed = self.charge_elapsed + Duration::from_secs_f32(to_full_s);
            self.charger = ChargerStatus::Charged;
            self.current_amps = 0.0;
        } else if to_timeout_s <= dt_s {
            self.soc = charged_soc(self.soc, to_timeout_s);
            self.charge_elapsed = CHARGE_TIMEOUT;
            self.charger = ChargerStatus::Fault;
            self.current_amps = 0.0;
        } else {
            self.soc = charged_soc(self.soc, dt_s);
            self.charge_elapsed = self.charge_elapsed + dt;
            self.current_amps = -charge_current_amps(self.soc);
        }
    }

    /// What a battery gauge on this cell reads, with the boost converter sagging by
    /// 0.2 V per ampere of load.
    pub fn reading(&self, load_amps: f32) -> BatteryReading {
        let v_boost_volts = if self.is_depleted() {
            0.0
        } else {
            BOOST_NOMINAL_VOLTS - 0.2 * load_amps.max(0.0)
        };
        BatteryReading {
            v_bat_volts: self.terminal_volts(),
            i_bat_amps: self.current_amps,
            v_boost_volts,
            charger: self.charger,
        }
    }
}

/// The charger's current at a state of charge, in amperes (CC then CV taper).
pub fn charge_current_amps(soc: f32) -> f32 {
    if soc < CV_START_SOC {
        CHARGE_CURRENT_AMPS
    } else {
        CHARGE_CURRENT_AMPS * (1.0 - soc).max(0.0) / (1.0 - CV_START_SOC)
    }
}

/// State of charge after charging for `t_s` seconds from `soc` (CC then CV, without
/// the termination: see [`charge_time_to_full_secs`]).
pub fn charged_soc(soc: f32, t_s: f32) -> f32 {
    let soc = soc.clamp(0.0, 1.0);
    let t_s = t_s.max(0.0);
    let (soc, t_cv) = if soc < CV_START_SOC {
        let t_cc = (CV_START_SOC - soc) * CAPACITY_AMP_SECS / CHARGE_CURRENT_AMPS;
        if t_s <= t_cc {
            return soc + CHARGE_CURRENT_AMPS * t_s / CAPACITY_AMP_SECS;
        }
        (CV_START_SOC, t_s - t_cc)
    } else {
        (soc, t_s)
    };
    1.0 - (1.0 - soc) * libm::expf(-t_cv / CV_TAU_SECS)
}

/// Seconds of charging from `soc` until the taper current falls to
/// [`CHARGE_TERMINATION_AMPS`] (zero if it already has).
pub fn charge_time_to_full_secs(soc: f32) -> f32 {
    let soc = soc.clamp(0.0, 1.0);
    let (t_cc, soc_cv) = if soc < CV_START_SOC {
        (
            (CV_START_SOC - soc) * CAPACITY_AMP_SECS / CHARGE_CURRENT_AMPS,
            CV_START_SOC,
        )
    } else {
        (0.0, soc)
    };
    let deficit = 1.0 - soc_cv;
    if deficit <= TERMINATION_DEFICIT {
        return t_cc;
    }
    t_cc + CV_TAU_SECS * libm::logf(deficit / TERMINATION_DEFICIT)
}

/// The state of charge whose open-circuit voltage is `volts` (the inverse of
/// [`ocv_volts`], clamped to [0, 1]): a gauge's estimate from a rested cell.
pub fn soc_from_ocv(volts: f32) -> f32 {
    if volts.is_nan() || volts <= OCV_TABLE[0].1 {
        return 0.0;
    }
    for pair in OCV_TABLE.windows(2) {
        let (s0, v0) = pair[0];
        let (s1, v1) = pair[1];
        if volts <= v1 {
            return s0 + (s1 - s0) * (volts - v0) / (v1 - v0);
        }
    }
    1.0
}

/// Open-circuit voltage at a state of charge, in volts.
pub fn ocv_volts(soc: f32) -> f32 {
    let soc = soc.clamp(0.0, 1.0);
    for pair in OCV_TABLE.windows(2) {
        let (s0, v0) = pair[0];
        let (s1, v1) = pair[1];
        if soc <= s1 {
            return v0 + (v1 - v0) * (soc - s0) / (s1 - s0);
        }
    }
    OCV_TABLE[OCV_TABLE.len() - 1].1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ocv_is_monotonic_and_spans_the_table() {
        assert!((ocv_volts(0.0) - 3.30).abs() < 1e-6);
        assert!((ocv_volts(1.0) - 4.20).abs() < 1e-6);
        let mut last = 0.0;
        for i in 0..=100 {
            let v = ocv_volts(i as f32 / 100.0);
            assert!(v >= last);
            last = v;
        }
    }

    #[test]
    fn sag_under_load() {
        let mut cell = LipoModel::new(0.5);
        cell.step(Duration::from_millis(10), 0.6, false);
        let sag = cell.open_circuit_volts() - cell.terminal_volts();
        assert!((sag - 0.09).abs() < 1e-4, "sag {sag}");
    }

    #[test]
    fn injected_fault_reports_until_unplugged() {
        let mut cell = LipoModel::new(0.2);
        cell.set_fault(true);
        cell.step(Duration::from_secs(1), 0.1, true);
        assert_eq!(cell.charger(), ChargerStatus::Fault);
        assert_eq!(cell.current_amps(), 0.0);
        cell.set_fault(false);
        cell.step(Duration::from_secs(1), 0.1, true);
        assert_eq!(
            cell.charger(),
            ChargerStatus::Fault,
            "latched while on the charger"
        );
        cell.step(Duration::from_secs(1), 0.1, false);
        cell.step(Duration::from_secs(1), 0.1, true);
        assert_eq!(cell.charger(), ChargerStatus::Charging);
    }

    #[test]
    fn one_long_step_equals_many_short_ones() {
        // Discharge, CC, the CC -> CV corner, the taper and the termination.
        for (soc, load, charger, secs) in [
            (0.9f32, 0.5f32, false, 600u64),
            (0.1, 0.3, true, 1200),
            (0.8, 0.3, true, 900),
            (0.2, 0.3, true, 3600),
        ] {
            let mut long = LipoModel::new(soc);
            long.step(Duration::from_secs(secs), load, charger);
            let mut short = LipoModel::new(soc);
            for _ in 0..secs * 30 {
                short.step(Duration::from_micros(33_333), load, charger);
            }
            // 30 steps of 33.333 ms fall 10 us short of a second each.
            short.step(Duration::from_micros(secs * 10), load, charger);
            assert!(
                (long.soc() - short.soc()).abs() < 2e-4,
                "{soc} {charger} {secs}: {} vs {}",
                long.soc(),
                short.soc()
            );
            assert_eq!(long.charger(), short.charger());
        }
    }

    #[test]
    fn charge_times_by_hand() {
        // CC from empty: 0.85 x 1440 As / 0.6 A = 2040 s; CV: 360 s ln(0.15 / 0.025).
        let want = 2040.0 + 360.0 * libm::logf(6.0);
        assert!((charge_time_to_full_secs(0.0) - want).abs() < 0.5);
        assert!((charged_soc(0.0, 2040.0) - 0.85).abs() < 1e-5);
        assert!((charged_soc(0.85, 360.0) - (1.0 - 0.15 / core::f32::consts::E)).abs() < 1e-5);
        assert_eq!(charge_time_to_full_secs(0.98), 0.0);
        for soc in [0.0f32, 0.02, 0.3, 0.6, 0.9, 1.0] {
            assert!((soc_from_ocv(ocv_volts(soc)) - soc).abs() < 1e-5, "{soc}");
        }
    }

    #[test]
    fn empty_cell_cuts_off() {
        let mut cell = LipoModel::new(0.0);
        cell.step(Duration::from_secs(1), 0.6, false);
        assert!(cell.is_depleted());
        assert_eq!(cell.terminal_volts(), CUTOFF_VOLTS);
        assert_eq!(cell.reading(0.6).v_boost_volts, 0.0);
    }
}
