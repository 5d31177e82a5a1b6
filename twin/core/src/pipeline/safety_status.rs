//! What the safety stage reports, as types: the step's status and the kind of
//! each active barrier row. Both stay enums through the pipeline, the totals and
//! the summary; their snake-case names appear only where they are serialized (the
//! step record's JSON, the MCAP log, the run summary, the digest).

use serde::Serialize;
use twin_barrier::{ConstraintKind, FilterStatus};

/// The safety stage's outcome in one step.
///
/// The variants are declared in the order of their names, so a map keyed by
/// status (the summary's steps per status) lists them as the sorted names did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyStatus {
    /// Some QP was infeasible; its robots braked.
    Infeasible,
    /// Some states or commands were not finite; those robots braked (with the
    /// barriers on or off).
    NonFiniteInput,
    /// Barriers off: every command passed through unchanged.
    #[default]
    PassThrough,
    /// Some QP was solved with already-violated rows relaxed.
    Relaxed,
    /// Every robot got a certified command.
    Solved,
    /// The solver failed on some QP; its robots braked.
    SolverFailed,
}

impl SafetyStatus {
    /// Every status, in name order.
    pub const ALL: [SafetyStatus; 6] = [
        Self::Infeasible,
        Self::NonFiniteInput,
        Self::PassThrough,
        Self::Relaxed,
        Self::Solved,
        Self::SolverFailed,
    ];

    /// The snake-case name, as serialized (`solved`, `pass_through`, ...).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Infeasible => "infeasible",
            Self::NonFiniteInput => "non_finite_input",
            Self::PassThrough => "pass_through",
            Self::Relaxed => "relaxed",
            Self::Solved => "solved",
            Self::SolverFailed => "solver_failed",
        }
    }
}

impl From<FilterStatus> for SafetyStatus {
    fn from(s: FilterStatus) -> Self {
        match s {
            FilterStatus::Solved => Self::Solved,
            FilterStatus::Relaxed => Self::Relaxed,
            FilterStatus::NonFiniteInput => Self::NonFiniteInput,
            FilterStatus::Infeasible => Self::Infeasible,
            FilterStatus::SolverFailed(_) => Self::SolverFailed,
        }
    }
}

/// Which barrier an active row certifies (the data-free part of
/// [`ConstraintKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RowKind {
    /// Two robots keep the safety distance.
    Pair,
    /// A robot keeps half of it from a wall.
    Boundary,
    /// A robot keeps its clearance from a static obstacle.
    Obstacle,
    /// A robot's speed bound.
    Speed,
    /// A robot's wheel limits.
    Drive,
}

impl RowKind {
    /// Every kind.
    pub const ALL: [RowKind; 5] = [
        Self::Pair,
        Self::Boundary,
        Self::Obstacle,
        Self::Speed,
        Self::Drive,
    ];

    /// The snake-case name, as serialized (`pair`, `boundary`, ...).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Pair => "pair",
            Self::Boundary => "boundary",
            Self::Obstacle => "obstacle",
            Self::Speed => "speed",
            Self::Drive => "drive",
        }
    }
}

impl From<ConstraintKind> for RowKind {
    fn from(k: ConstraintKind) -> Self {
        match k {
            ConstraintKind::Pair { .. } => Self::Pair,
            ConstraintKind::Boundary { .. } => Self::Boundary,
            ConstraintKind::Obstacle { .. } => Self::Obstacle,
            ConstraintKind::Speed { .. } => Self::Speed,
            ConstraintKind::Drive { .. } => Self::Drive,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twin_barrier::SolveFailure;

    /// `name` and serde give the same string; the summary's map order is the
    /// names' order.
    #[test]
    fn status_names_are_what_serde_writes_and_sorted() {
        for s in SafetyStatus::ALL {
            assert_eq!(
                serde_json::to_string(&s).unwrap(),
                format!("\"{}\"", s.name())
            );
        }
        assert!(SafetyStatus::ALL.windows(2).all(|w| w[0] < w[1]));
        assert!(
            SafetyStatus::ALL
                .windows(2)
                .all(|w| w[0].name() < w[1].name())
        );
    }

    /// The stage reports the filter's own status names (as `twin barrier` does).
    #[test]
    fn filter_statuses_keep_their_names() {
        for f in [
            FilterStatus::Solved,
            FilterStatus::Relaxed,
            FilterStatus::NonFiniteInput,
            FilterStatus::Infeasible,
            FilterStatus::SolverFailed(SolveFailure::MaxIterations),
        ] {
            assert_eq!(SafetyStatus::from(f).name(), f.name());
        }
    }

    #[test]
    fn row_kind_names_are_what_serde_writes() {
        for k in RowKind::ALL {
            assert_eq!(
                serde_json::to_string(&k).unwrap(),
                format!("\"{}\"", k.name())
            );
        }
    }
}
