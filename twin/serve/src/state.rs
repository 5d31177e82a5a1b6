//! An experiment's life as persisted states:
//!
//! ```text
//! submitted -> verifying -> queued -> running -> done | failed
//!                  |                     |
//!                  +-> rejected | failed +-> (queued again after a restart)
//! any waiting or working state -> cancelled
//! ```
//!
//! Every transition is a row of the database's `transitions` table; only
//! those [`State::can_become`] allows are made.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Where an experiment is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum State {
    /// Accepted and stored; waiting for a verifier.
    Submitted,
    /// Its Monte Carlo verification is running.
    Verifying,
    /// Verified; waiting in the run queue (first come, first served).
    Queued,
    /// Running in the twin (or the mixed world).
    Running,
    /// Ran to its end; results stored.
    Done,
    /// Could not run to its end (the script failed, a limit, the twin
    /// failed, interrupted too often); the reason says which.
    Failed,
    /// Verification says it may not run (the testbed's errors, or barriers
    /// off requested without a passing verdict).
    Rejected,
    /// Cancelled by its owner or an admin.
    Cancelled,
}

impl State {
    pub const ALL: [State; 8] = [
        State::Submitted,
        State::Verifying,
        State::Queued,
        State::Running,
        State::Done,
        State::Failed,
        State::Rejected,
        State::Cancelled,
    ];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            State::Submitted => "submitted",
            State::Verifying => "verifying",
            State::Queued => "queued",
            State::Running => "running",
            State::Done => "done",
            State::Failed => "failed",
            State::Rejected => "rejected",
            State::Cancelled => "cancelled",
        }
    }

    /// Whether nothing more will happen to the experiment.
    #[must_use]
    pub fn is_final(self) -> bool {
        matches!(
            self,
            State::Done | State::Failed | State::Rejected | State::Cancelled
        )
    }

    /// Whether a worker holds the experiment.
    #[must_use]
    pub fn is_working(self) -> bool {
        matches!(self, State::Verifying | State::Running)
    }

    /// The transitions the pipeline makes.
    #[must_use]
    pub fn can_become(self, next: State) -> bool {
        use State::*;
        match (self, next) {
            (Submitted, Verifying) => true,
            // Verification done, refused, failed; or a restart: verify again.
            (Verifying, Queued | Rejected | Failed | Submitted) => true,
            (Queued, Running) => true,
            // A restart puts a run back in the queue.
            (Running, Done | Failed | Queued) => true,
            (Submitted | Verifying | Queued | Running, Cancelled) => true,
            _ => false,
        }
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for State {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        State::ALL
            .into_iter()
            .find(|st| st.name() == s)
            .ok_or_else(|| format!("no state {s:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in State::ALL {
            assert_eq!(s.name().parse::<State>().unwrap(), s);
            assert_eq!(serde_json::to_string(&s).unwrap(), format!("\"{s}\""));
        }
    }

    #[test]
    fn final_states_go_nowhere() {
        for s in State::ALL.into_iter().filter(|s| s.is_final()) {
            assert!(State::ALL.into_iter().all(|n| !s.can_become(n)), "{s}");
        }
    }

    #[test]
    fn the_happy_path_and_no_shortcuts() {
        use State::*;
        for [a, b] in [
            [Submitted, Verifying],
            [Verifying, Queued],
            [Queued, Running],
            [Running, Done],
        ] {
            assert!(a.can_become(b), "{a} -> {b}");
        }
        assert!(!Submitted.can_become(Running));
        assert!(!Submitted.can_become(Done));
        assert!(!Queued.can_become(Done));
        assert!(!Running.can_become(Rejected));
        // Every non-final state can be cancelled.
        for s in State::ALL.into_iter().filter(|s| !s.is_final()) {
            assert!(s.can_become(Cancelled), "{s}");
        }
    }
}
