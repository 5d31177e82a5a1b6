//! Bit-exact digests of runs: the same scene and seed must give the same
//! digest, on the same build.

use sha2::{Digest, Sha256};

use crate::pipeline::StepRecord;

/// Running SHA-256 over the bits of every step's true and observed poses,
/// velocities, nominal, safe and applied commands, the safety filter's
/// status, contacts (bodies, points, normals, impulses) and damage.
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
            .chain(&r.observed_poses)
            .chain(&r.velocities)
            .chain(&r.poses_after)
        {
            p.iter().for_each(|v| put(*v));
        }
        for c in r.nominal.iter().chain(&r.safe).chain(&r.applied) {
            c.iter().for_each(|v| put(*v));
        }
        for c in &r.contacts {
            c.point_m.iter().chain(&c.normal).for_each(|v| put(*v));
            put(c.impulse_ns);
        }
        r.damage_j.iter().for_each(|v| put(*v));
        for c in &r.contacts {
            self.hasher.update(format!("{:?}{:?}", c.a, c.b).as_bytes());
        }
        self.hasher.update(r.safety_status.name().as_bytes());
        for (m, b) in r.modified.iter().zip(&r.braked) {
            self.hasher.update([u8::from(*m), u8::from(*b)]);
        }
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
