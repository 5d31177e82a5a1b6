//! Link health per robot: when it was last heard, its heartbeats, and probes
//! (msgType 22, which every robot answers) for the round trip and the loss rate.
//!
//! Replies carry no sequence number: a reply answers the newest unanswered probe,
//! which is exact while the round trip is shorter than the probe period (100 ms at
//! 10 Hz, against about 1 ms on a LAN). A probe unanswered for
//! [`PROBE_GRACE_S`] counts as lost.

use std::collections::VecDeque;
use std::time::Instant;

use firmware::hal::ChargerStatus;
use firmware::protocol::Heartbeat;
use serde::Serialize;

/// Probes kept for the loss rate.
pub const PROBE_WINDOW: usize = 50;
/// A probe unanswered for this long is lost (s).
pub const PROBE_GRACE_S: f64 = 0.2;

#[derive(Debug, Clone, Copy)]
struct Probe {
    sent: Instant,
    answered: bool,
}

/// What the bridge knows about one robot's link. Times are given to each call, so
/// tests control the clock.
#[derive(Debug, Clone, Default)]
pub struct LinkHealth {
    /// Registrations answered (more than one: the robot rebooted).
    pub registrations: u64,
    /// When it last registered.
    pub registered_at: Option<Instant>,
    /// When anything last arrived from it.
    pub last_heard: Option<Instant>,
    /// Heartbeats received.
    pub heartbeats: u64,
    /// The newest heartbeat.
    pub last_heartbeat: Option<Heartbeat>,
    /// Status (90) and error (91) messages received.
    pub statuses: u64,
    /// Error messages (91) received.
    pub errors: u64,
    /// Datagrams of any kind sent to it.
    pub datagrams_sent: u64,
    /// Velocity commands sent.
    pub commands_sent: u64,
    /// Stop commands sent by the failsafes.
    pub stops_sent: u64,
    /// Probes sent.
    pub probes_sent: u64,
    /// Probes answered.
    pub probes_answered: u64,
    /// The newest round trip (s).
    pub rtt_last_s: Option<f64>,
    /// The largest round trip (s).
    pub rtt_max_s: f64,
    /// Battery voltage from the newest heartbeat or probe reply (V).
    pub battery_volts: Option<f64>,
    /// The newest charger status word ("charging", "charged", "charging
    /// failed"), whatever came since.
    pub last_charger_word: Option<ChargerStatus>,
    /// What its charger does, from its newest heartbeat or status message
    /// (see [`LinkHealth::charger`]); `None` before either.
    pub charger: Option<ChargerStatus>,
    probes: VecDeque<Probe>,
}

impl LinkHealth {
    /// Something valid arrived from the robot.
    pub fn heard(&mut self, now: Instant) {
        self.last_heard = Some(now);
    }

    /// The robot (re-)registered.
    pub fn registered(&mut self, now: Instant) {
        self.registrations += 1;
        self.registered_at = Some(now);
        self.heard(now);
        // Probes sent before a reboot will never be answered: forget them.
        self.probes.clear();
    }

    /// A heartbeat arrived.
    pub fn heartbeat(&mut self, now: Instant, h: Heartbeat) {
        self.heard(now);
        self.heartbeats += 1;
        self.battery_volts = Some(f64::from(h.v_bat_volts));
        self.last_heartbeat = Some(h);
        self.charger = Some(self.charger_from(&h));
    }

    /// A status message (msgType 90) arrived with text `msg`: a charger word
    /// sets the charger state at once (the firmware sends it when the state
    /// changes, before the next heartbeat could tell).
    pub fn status(&mut self, now: Instant, msg: &str) {
        self.heard(now);
        self.statuses += 1;
        let word = match msg {
            "charging" => ChargerStatus::Charging,
            "charged" => ChargerStatus::Charged,
            "charging failed" => ChargerStatus::Fault,
            _ => return,
        };
        self.last_charger_word = Some(word);
        self.charger = Some(word);
    }

    /// The charger state a heartbeat shows. Its `charging` flag says
    /// "charging" alone; past that, the battery current tells whether power
    /// comes in: the firmware's charger carries the robot's whole load once
    /// the cell is full or faulted (`iBat` = 0), while a robot off its pad
    /// draws its electronics' current at least (`iBat` > 0). On a pad and
    /// not charging, the newest status word says which ("charged" unless it
    /// said "charging failed").
    fn charger_from(&self, h: &Heartbeat) -> ChargerStatus {
        if h.charging {
            ChargerStatus::Charging
        } else if h.i_bat_amps > 0.0 {
            ChargerStatus::Unplugged
        } else if self.last_charger_word == Some(ChargerStatus::Fault) {
            ChargerStatus::Fault
        } else {
            ChargerStatus::Charged
        }
    }

    /// A probe went out.
    pub fn probe_sent(&mut self, now: Instant) {
        self.probes_sent += 1;
        if self.probes.len() == PROBE_WINDOW {
            self.probes.pop_front();
        }
        self.probes.push_back(Probe {
            sent: now,
            answered: false,
        });
    }

    /// A probe reply (msgType 22 answer) arrived; returns its round trip (s).
    pub fn probe_answered(&mut self, now: Instant, v_bat_volts: f32) -> Option<f64> {
        self.heard(now);
        self.battery_volts = Some(f64::from(v_bat_volts));
        let probe = self.probes.iter_mut().rev().find(|p| !p.answered)?;
        probe.answered = true;
        self.probes_answered += 1;
        let rtt_s = (now - probe.sent).as_secs_f64();
        self.rtt_last_s = Some(rtt_s);
        self.rtt_max_s = self.rtt_max_s.max(rtt_s);
        Some(rtt_s)
    }

    /// Seconds since the robot was last heard; `None` if never.
    #[must_use]
    pub fn silent_for_s(&self, now: Instant) -> Option<f64> {
        self.last_heard
            .map(|t| now.saturating_duration_since(t).as_secs_f64())
    }

    /// Fraction of the recent probes (at most [`PROBE_WINDOW`], older than
    /// [`PROBE_GRACE_S`]) that went unanswered; `None` before any such probe.
    #[must_use]
    pub fn loss_rate(&self, now: Instant) -> Option<f64> {
        let settled: Vec<&Probe> = self
            .probes
            .iter()
            .filter(|p| p.answered || (now - p.sent).as_secs_f64() >= PROBE_GRACE_S)
            .collect();
        if settled.is_empty() {
            return None;
        }
        let lost = settled.iter().filter(|p| !p.answered).count();
        Some(lost as f64 / settled.len() as f64)
    }

    /// A snapshot in seconds, for reports.
    #[must_use]
    pub fn report(&self, now: Instant) -> LinkReport {
        LinkReport {
            registrations: self.registrations,
            silent_for_s: self.silent_for_s(now),
            heartbeats: self.heartbeats,
            msg_rec_rate_hz: self.last_heartbeat.map(|h| f64::from(h.msg_rec_rate_hz)),
            wheel_rps: self
                .last_heartbeat
                .map(|h| [f64::from(h.rps_l), f64::from(h.rps_r)]),
            charging: self.last_heartbeat.map(|h| h.charging),
            charger: self.charger.map(charger_name),
            battery_volts: self.battery_volts,
            statuses: self.statuses,
            errors: self.errors,
            datagrams_sent: self.datagrams_sent,
            commands_sent: self.commands_sent,
            stops_sent: self.stops_sent,
            probes_sent: self.probes_sent,
            probes_answered: self.probes_answered,
            loss_rate: self.loss_rate(now),
            rtt_last_s: self.rtt_last_s,
            rtt_max_s: self.rtt_max_s,
        }
    }
}

/// One robot's link at one moment (what `hwbridge status` prints).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkReport {
    /// Registrations (more than one: it rebooted).
    pub registrations: u64,
    /// Seconds since anything arrived from it.
    pub silent_for_s: Option<f64>,
    /// Heartbeats received.
    pub heartbeats: u64,
    /// Valid messages per second the robot received (its newest heartbeat).
    pub msg_rec_rate_hz: Option<f64>,
    /// Wheel speeds `[left, right]` (rev/s, its newest heartbeat).
    pub wheel_rps: Option<[f64; 2]>,
    /// Whether it is charging (its newest heartbeat).
    pub charging: Option<bool>,
    /// What its charger does: "unplugged", "charging", "charged" or
    /// "fault" (its newest heartbeat or status message).
    pub charger: Option<&'static str>,
    /// Battery voltage (V).
    pub battery_volts: Option<f64>,
    /// Status messages received.
    pub statuses: u64,
    /// Error messages received.
    pub errors: u64,
    /// Datagrams of any kind sent to it.
    pub datagrams_sent: u64,
    /// Velocity commands sent.
    pub commands_sent: u64,
    /// Failsafe stops sent.
    pub stops_sent: u64,
    /// Probes sent.
    pub probes_sent: u64,
    /// Probes answered.
    pub probes_answered: u64,
    /// Fraction of recent probes lost.
    pub loss_rate: Option<f64>,
    /// Newest round trip (s).
    pub rtt_last_s: Option<f64>,
    /// Largest round trip (s).
    pub rtt_max_s: f64,
}

/// A charger state's name in reports (the twin's names).
#[must_use]
pub fn charger_name(c: ChargerStatus) -> &'static str {
    match c {
        ChargerStatus::Unplugged => "unplugged",
        ChargerStatus::Charging => "charging",
        ChargerStatus::Charged => "charged",
        ChargerStatus::Fault => "fault",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn at(t0: Instant, ms: u64) -> Instant {
        t0 + Duration::from_millis(ms)
    }

    #[test]
    fn replies_answer_the_newest_probe_and_old_ones_count_as_lost() {
        let t0 = Instant::now();
        let mut link = LinkHealth::default();
        link.registered(t0);
        link.probe_sent(at(t0, 0));
        link.probe_sent(at(t0, 100));
        let rtt = link.probe_answered(at(t0, 102), 4.0).unwrap();
        assert!((rtt - 0.002).abs() < 1e-9);
        // The first probe is still within its grace period: not yet lost.
        assert_eq!(link.loss_rate(at(t0, 150)), Some(0.0));
        assert_eq!(link.loss_rate(at(t0, 250)), Some(0.5));
        assert_eq!(link.probes_answered, 1);
        assert_eq!(link.battery_volts, Some(4.0));
    }

    #[test]
    fn silence_and_reboot() {
        let t0 = Instant::now();
        let mut link = LinkHealth::default();
        assert_eq!(link.silent_for_s(t0), None);
        assert_eq!(link.loss_rate(t0), None);
        link.registered(t0);
        link.probe_sent(at(t0, 10));
        assert!((link.silent_for_s(at(t0, 500)).unwrap() - 0.5).abs() < 1e-9);
        // A reboot forgets probes that can never be answered.
        link.registered(at(t0, 600));
        assert_eq!(link.registrations, 2);
        assert_eq!(link.loss_rate(at(t0, 900)), None);
        assert_eq!(link.probe_answered(at(t0, 900), 4.0), None);
    }

    fn beat(charging: bool, i_bat_amps: f32) -> Heartbeat {
        Heartbeat {
            v_bat_volts: 3.9,
            i_bat_amps,
            charging,
            ..Heartbeat::default()
        }
    }

    #[test]
    fn the_charger_state_follows_status_words_and_heartbeats() {
        let t0 = Instant::now();
        let mut link = LinkHealth::default();
        assert_eq!(link.charger, None);
        // Off the pad: the robot draws current.
        link.heartbeat(t0, beat(false, 0.15));
        assert_eq!(link.charger, Some(ChargerStatus::Unplugged));
        // Docked: the status word comes first, the heartbeat agrees.
        link.status(at(t0, 10), "charging");
        assert_eq!(link.charger, Some(ChargerStatus::Charging));
        link.heartbeat(at(t0, 900), beat(true, -0.3));
        assert_eq!(link.charger, Some(ChargerStatus::Charging));
        // Full: "charged", and the charger carries the load (iBat = 0).
        link.status(at(t0, 1000), "charged");
        link.heartbeat(at(t0, 1900), beat(false, 0.0));
        assert_eq!(link.charger, Some(ChargerStatus::Charged));
        assert_eq!(link.report(at(t0, 1900)).charger, Some("charged"));
        // Driven off the pad: no word is sent, the current says it.
        link.heartbeat(at(t0, 2900), beat(false, 0.4));
        assert_eq!(link.charger, Some(ChargerStatus::Unplugged));
        // A faulty pad: "charging failed" holds while power comes in.
        link.status(at(t0, 3000), "charging failed");
        link.heartbeat(at(t0, 3900), beat(false, 0.0));
        assert_eq!(link.charger, Some(ChargerStatus::Fault));
        // Other status texts leave the charger alone but are counted.
        link.status(at(t0, 4000), "battery warning");
        assert_eq!(link.charger, Some(ChargerStatus::Fault));
        assert_eq!(link.statuses, 4);
    }
}
