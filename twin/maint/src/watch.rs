//! Watching the robots of a cycle while they drive: injected software
//! freezes, robots that stop answering, flat batteries, and the battery
//! traces.
//!
//! A robot's firmware sends a heartbeat once per second; a robot not heard
//! for [`Watch::heartbeat_timeout_s`] is taken to be frozen and out of
//! rotation. Virtual robots stop "beating" when a freeze is injected (their
//! motors stop, their electronics keep drawing current); physical robots are
//! heard while the bridge tracks them (`StepRecord::lost` is false: its
//! link health counts heartbeats and probe replies).

use twin_core::pipeline::StepRecord;

/// The robots of one cycle's twin (scene order).
#[derive(Debug, Clone)]
pub struct Watch {
    /// A robot not heard for this long is frozen (s).
    pub heartbeat_timeout_s: f64,
    /// Injected freezes: robot `j` freezes at this twin time (s).
    freeze_at_s: Vec<Option<f64>>,
    last_heard_s: Vec<f64>,
    frozen: Vec<bool>,
    cut_off: Vec<bool>,
}

/// What changed about a robot at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Noticed {
    /// Robot `j` has not been heard for the timeout: frozen.
    Frozen(usize),
    /// Robot `j`'s battery went flat.
    CutOff(usize),
}

impl Watch {
    /// Watches `n` robots; robot `j` freezes at `freeze_at_s[j]` (twin time).
    #[must_use]
    pub fn new(freeze_at_s: Vec<Option<f64>>, heartbeat_timeout_s: f64) -> Self {
        let n = freeze_at_s.len();
        Self {
            heartbeat_timeout_s,
            freeze_at_s,
            last_heard_s: vec![0.0; n],
            frozen: vec![false; n],
            cut_off: vec![false; n],
        }
    }

    /// Whether robot `j`'s software is frozen at twin time `t_s` (it no
    /// longer obeys: its commands must be zero).
    #[must_use]
    pub fn is_stalled(&self, j: usize, t_s: f64) -> bool {
        self.freeze_at_s[j].is_some_and(|f| t_s >= f)
    }

    /// Whether robot `j` was found frozen.
    #[must_use]
    pub fn is_frozen(&self, j: usize) -> bool {
        self.frozen[j]
    }

    /// Whether robot `j` is out of this cycle (frozen or cut off).
    #[must_use]
    pub fn is_out(&self, j: usize) -> bool {
        self.frozen[j] || self.cut_off[j]
    }

    /// Zeroes the commands of stalled robots for the step at `t_s`.
    pub fn hold_stalled(&self, t_s: f64, commands: &mut [[f64; 2]]) {
        for (j, u) in commands.iter_mut().enumerate() {
            if j < self.freeze_at_s.len() && self.is_stalled(j, t_s) {
                *u = [0.0, 0.0];
            }
        }
    }

    /// Takes the step that ended at `record.time_s + dt_s`; returns what
    /// it noticed.
    pub fn observe(&mut self, record: &StepRecord, dt_s: f64, out: &mut Vec<Noticed>) {
        out.clear();
        let t = record.time_s + dt_s;
        for j in 0..self.frozen.len() {
            let heard = !self.is_stalled(j, t) && !record.lost.get(j).copied().unwrap_or(false);
            if heard {
                self.last_heard_s[j] = t;
            } else if !self.frozen[j] && t - self.last_heard_s[j] >= self.heartbeat_timeout_s {
                self.frozen[j] = true;
                out.push(Noticed::Frozen(j));
            }
            let flat = record.battery.get(j).is_some_and(|b| b.cut_off);
            if flat && !self.cut_off[j] {
                self.cut_off[j] = true;
                out.push(Noticed::CutOff(j));
            }
        }
    }
}
