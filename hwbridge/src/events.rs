//! What happened to the robots and why: registrations, losses and recoveries,
//! failsafe stops, the twin stalling, the robots' own status and error messages.
//! Kept in order of time; `hwbridge status --json` and the twin's `bridge.json`
//! print them.

use serde::Serialize;

/// Most events kept (later ones are only counted).
pub const MAX_EVENTS: usize = 10_000;

/// Why a physical robot cannot be followed (the bridge's view; the twin's
/// `Lost` is the same without `Unregistered`, which it reads as a dead link).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// Registered, heard recently, its pose is fresh.
    Tracked,
    /// It has not registered with this bridge.
    Unregistered,
    /// Nothing heard from it within `failsafe.link_timeout_s`.
    LinkDown,
    /// No pose has ever been observed.
    NeverSeen,
    /// Its newest pose is older than `failsafe.pose_stale_s`.
    Stale,
}

impl Condition {
    /// Whether the twin may follow and command the robot.
    #[must_use]
    pub fn is_tracked(self) -> bool {
        self == Condition::Tracked
    }
}

/// One event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Seconds since the bridge started.
    pub at_s: f64,
    /// The robot's scene id, if it concerns one robot.
    pub robot: Option<u32>,
    /// What happened.
    #[serde(flatten)]
    pub kind: EventKind,
}

/// What happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    /// The robot registered (`registration` > 1: it rebooted, or an answer was lost,
    /// and rejoined); the limits were sent.
    Registered {
        /// Its MAC.
        mac: String,
        /// Where its datagrams come from.
        addr: String,
        /// How many times it has registered.
        registration: u64,
    },
    /// A MAC not in the registry asked to register (reported once per MAC).
    UnknownRobot {
        /// Its MAC.
        mac: String,
    },
    /// The robot can no longer be followed; while the run is on, the bridge stops it.
    Lost {
        /// Why.
        condition: Condition,
    },
    /// The robot is followed again.
    Recovered {
        /// How long it was lost (s).
        after_s: f64,
    },
    /// No command from the twin for longer than `failsafe.twin_stall_s`: every robot
    /// is stopped until commands resume.
    TwinStalled {
        /// Seconds since the last command.
        silent_s: f64,
    },
    /// Commands resumed after a stall.
    TwinResumed {
        /// How long the twin was silent (s).
        stalled_for_s: f64,
    },
    /// The run ended: every robot was told to stop.
    Finished,
    /// A thread of the command path asked for real-time priority
    /// (`realtime_priority`): granted, or refused and why (it runs at normal
    /// priority).
    Realtime {
        /// `caller` (the thread that started the bridge) or `io`.
        thread: String,
        /// The `SCHED_FIFO` priority asked for.
        priority: u8,
        /// Why it was refused (`None`: granted).
        refused: Option<String>,
    },
    /// A status message (90) from the robot.
    Status {
        /// Its text.
        msg: String,
        /// Its parameters.
        parameters: Option<String>,
    },
    /// An error message (91) from the robot (it rejected something we sent).
    RobotError {
        /// Its text.
        msg: String,
        /// Its parameters.
        parameters: Option<String>,
    },
}

/// The event log.
#[derive(Debug, Clone, Default)]
pub struct EventLog {
    events: Vec<Event>,
    /// Events not kept because the log was full.
    pub dropped: u64,
}

impl EventLog {
    /// Appends an event.
    pub fn push(&mut self, at_s: f64, robot: Option<u32>, kind: EventKind) {
        if self.events.len() < MAX_EVENTS {
            self.events.push(Event { at_s, robot, kind });
        } else {
            self.dropped += 1;
        }
    }

    /// Every kept event, in order.
    #[must_use]
    pub fn events(&self) -> &[Event] {
        &self.events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_serialize_flat_and_the_log_is_bounded() {
        let e = Event {
            at_s: 1.5,
            robot: Some(3),
            kind: EventKind::Lost {
                condition: Condition::LinkDown,
            },
        };
        assert_eq!(
            serde_json::to_string(&e).unwrap(),
            r#"{"at_s":1.5,"robot":3,"event":"lost","condition":"link_down"}"#
        );
        let mut log = EventLog::default();
        for _ in 0..MAX_EVENTS + 2 {
            log.push(0.0, None, EventKind::Finished);
        }
        assert_eq!(log.events().len(), MAX_EVENTS);
        assert_eq!(log.dropped, 2);
    }
}
