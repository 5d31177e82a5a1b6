//! Turns battery readings into the robot's status messages: "charging", "charged",
//! "charging failed" when the charger's state changes, and "battery warning" when the
//! voltage falls below 3.5 V (re-armed once it is back above 3.55 V, so a voltage
//! hovering at the threshold does not flood the server).

use crate::hal::{BatteryReading, ChargerStatus};

/// Below this terminal voltage the robot reports "battery warning", in volts.
pub const BATT_WARNING_VOLTS: f32 = 3.5;
/// The warning re-arms above this voltage, in volts.
pub const BATT_WARNING_REARM_VOLTS: f32 = 3.55;
/// Below this terminal voltage msgType 23 answers `battEmpty: true`, in volts.
pub const BATT_EMPTY_VOLTS: f32 = 3.4;

/// Something the server should hear about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BatteryEvent {
    /// The charger started charging.
    Charging,
    /// The charge completed.
    Charged,
    /// The charger reported a fault.
    ChargingFailed,
    /// The voltage dropped below [`BATT_WARNING_VOLTS`]; carries the reading in volts.
    Warning(f32),
}

impl BatteryEvent {
    /// The status text sent in msgType 90.
    pub fn text(&self) -> &'static str {
        match self {
            BatteryEvent::Charging => "charging",
            BatteryEvent::Charged => "charged",
            BatteryEvent::ChargingFailed => "charging failed",
            BatteryEvent::Warning(_) => "battery warning",
        }
    }
}

/// Remembers the last charger state and whether the warning is armed.
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryMonitor {
    last_charger: ChargerStatus,
    warning_armed: bool,
    last: BatteryReading,
}

impl Default for BatteryMonitor {
    fn default() -> Self {
        Self {
            last_charger: ChargerStatus::Unplugged,
            warning_armed: true,
            last: BatteryReading::default(),
        }
    }
}

impl BatteryMonitor {
    /// The latest reading passed to [`update`](Self::update).
    pub fn last(&self) -> &BatteryReading {
        &self.last
    }

    /// Whether msgType 23 should answer "empty".
    pub fn is_empty(&self) -> bool {
        self.last.v_bat_volts < BATT_EMPTY_VOLTS
    }

    /// Forgets what was already reported, so that the next reading reports the
    /// charger's state and a low voltage again: called on registration, because
    /// status messages before it had nowhere to go.
    pub fn report_again(&mut self) {
        self.last_charger = ChargerStatus::Unplugged;
        self.warning_armed = true;
    }

    /// Takes a new reading; returns what changed (at most one charger event and one
    /// warning).
    pub fn update(&mut self, reading: BatteryReading) -> heapless::Vec<BatteryEvent, 2> {
        let mut events = heapless::Vec::new();
        if reading.charger != self.last_charger {
            let event = match reading.charger {
                ChargerStatus::Charging => Some(BatteryEvent::Charging),
                ChargerStatus::Charged => Some(BatteryEvent::Charged),
                ChargerStatus::Fault => Some(BatteryEvent::ChargingFailed),
                ChargerStatus::Unplugged => None,
            };
            if let Some(e) = event {
                // Capacity 2, at most two pushes: cannot fail.
                let _ = events.push(e);
            }
            self.last_charger = reading.charger;
        }
        let v = reading.v_bat_volts;
        if self.warning_armed && v < BATT_WARNING_VOLTS {
            self.warning_armed = false;
            let _ = events.push(BatteryEvent::Warning(v));
        } else if v > BATT_WARNING_REARM_VOLTS {
            self.warning_armed = true;
        }
        self.last = reading;
        events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(v: f32, charger: ChargerStatus) -> BatteryReading {
        BatteryReading {
            v_bat_volts: v,
            charger,
            ..BatteryReading::default()
        }
    }

    #[test]
    fn warning_fires_once_with_hysteresis() {
        let mut m = BatteryMonitor::default();
        assert!(m.update(at(3.6, ChargerStatus::Unplugged)).is_empty());
        assert_eq!(
            m.update(at(3.49, ChargerStatus::Unplugged)).as_slice(),
            &[BatteryEvent::Warning(3.49)]
        );
        assert!(m.update(at(3.52, ChargerStatus::Unplugged)).is_empty());
        assert!(
            m.update(at(3.48, ChargerStatus::Unplugged)).is_empty(),
            "not re-armed yet"
        );
        assert!(m.update(at(3.56, ChargerStatus::Unplugged)).is_empty());
        assert_eq!(m.update(at(3.45, ChargerStatus::Unplugged)).len(), 1);
    }

    #[test]
    fn charger_transitions_become_status_texts() {
        let mut m = BatteryMonitor::default();
        let texts: [&[&str]; 4] = [&["charging"], &["charged"], &[], &["charging failed"]];
        let states = [
            ChargerStatus::Charging,
            ChargerStatus::Charged,
            ChargerStatus::Unplugged,
            ChargerStatus::Fault,
        ];
        for (state, want) in states.into_iter().zip(texts) {
            let got = m.update(at(4.0, state));
            let got: heapless::Vec<&str, 2> = got.iter().map(|e| e.text()).collect();
            assert_eq!(got.as_slice(), want);
        }
    }
}
