//! Bit-exact digests of runs: the same scene and seed must give the same
//! digest, on the same build.

use sha2::{Digest, Sha256};

use crate::pipeline::StepRecord;

/// Running SHA-256 over the bits of every step's true poses, velocities,
/// commands and damage.
#[derive(Debug, Clone, Default)]
pub struct RunDigest {
    hasher: Sha256,
}

impl RunDigest {
    /// Adds one step.
    pub fn add(&mut self, r: &StepRecord) {
        let mut put = |v: f64| self.hasher.update(v.to_bits().to_le_bytes());
        for p in r
            .true_poses
            .iter()
            .chain(&r.velocities)
            .chain(&r.poses_after)
        {
            p.iter().for_each(|v| put(*v));
        }
        for c in r.safe.iter().chain(&r.applied) {
            c.iter().for_each(|v| put(*v));
        }
        r.damage_j.iter().for_each(|v| put(*v));
    }

    /// The digest in hex.
    #[must_use]
    pub fn hex(self) -> String {
        self.hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}
