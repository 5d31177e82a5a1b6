//! A robot's id, as its scene names it, kept apart from its index.
//!
//! Every per-robot slice of the twin (poses, commands, summaries) is in
//! scene order, and a robot's *index* is its position there (`usize`). Its
//! *id* ([`RobotId`]) is the number the scene gives it (`[[robots]] id`):
//! the one users, controllers' parameters, the testbed's scripts and the
//! physical robots know it by. The two differ as soon as a scene's ids are
//! not `0..n` (a mixed scene names its physical robots by their own ids),
//! so they are distinct types: an id cannot index a slice, and an index
//! cannot be passed where an id is wanted.

use std::fmt;
use std::ops::RangeInclusive;

use serde::{Deserialize, Serialize};

/// Marker ids the tracker reserves for the arena's reference markers.
pub const REFERENCE_MARKERS: RangeInclusive<u32> = 47..=50;

/// A robot's id as its scene gives it. Serialized as the bare number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct RobotId(pub u32);

impl RobotId {
    /// The number itself (for the wire: protocols, file formats).
    #[must_use]
    pub const fn get(self) -> u32 {
        self.0
    }

    /// The ArUco marker a robot with this id carries unless its scene says
    /// otherwise: its id, skipping the arena's reference markers (ids
    /// from 47 on are shifted past them).
    #[must_use]
    pub fn default_marker(self) -> u32 {
        if self.0 < *REFERENCE_MARKERS.start() {
            self.0
        } else {
            self.0
                .saturating_add(REFERENCE_MARKERS.end() - REFERENCE_MARKERS.start() + 1)
        }
    }
}

impl fmt::Display for RobotId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl From<RobotId> for u32 {
    fn from(id: RobotId) -> u32 {
        id.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_id_serializes_as_its_number_and_prints_as_one() {
        let id = RobotId(7);
        assert_eq!(serde_json::to_string(&id).unwrap(), "7");
        assert_eq!(serde_json::from_str::<RobotId>("7").unwrap(), id);
        assert_eq!(format!("robot {id}"), "robot 7");
        assert_eq!(
            format!("{:?}", [RobotId(1), RobotId(2)]),
            "[RobotId(1), RobotId(2)]"
        );
    }

    #[test]
    fn default_markers_skip_the_reference_markers() {
        let markers: Vec<u32> = [0, 46, 47, 48, 50, 51]
            .map(|i| RobotId(i).default_marker())
            .to_vec();
        assert_eq!(markers, [0, 46, 51, 52, 54, 55]);
        assert!((0..200).all(|i| !REFERENCE_MARKERS.contains(&RobotId(i).default_marker())));
    }
}
