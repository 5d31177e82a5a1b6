//! `cargo bench -p twin-barrier`: CPU time of the safety filter per call,
//! every variant on the same recorded inputs, in one run, on two scenes:
//!
//! - `crowd` ([`crowd`]): the crossing crowd, N = 25, 100, 400 unicycles on
//!   a 0.3 m grid driving to their mirror positions, the filter set up as
//!   `twin run` sets it up; per-step figures over the whole run, the
//!   clarabel-only solver path as the baseline.
//! - `random` ([`random`]): random placements at the Robotarium's density
//!   (few pairs interact), N = 10 .. 1000, against the dense QP.
//!
//! Environment: `TWIN_BARRIER_SCENE` (`crowd` | `random`), `TWIN_BARRIER_N`,
//! `TWIN_BARRIER_PROFILE` (`rps` | `paper`) run a part; see each module
//! for its own settings.

mod crowd;
mod random;

use twin_barrier::Profile;

/// The parts of the bench to run (all by default).
pub struct Only {
    scene: Option<String>,
    n: Option<usize>,
    profile: Option<String>,
}

impl Only {
    fn from_env() -> Self {
        let env = |k: &str| std::env::var(k).ok();
        Self {
            scene: env("TWIN_BARRIER_SCENE"),
            n: env("TWIN_BARRIER_N").and_then(|v| v.parse().ok()),
            profile: env("TWIN_BARRIER_PROFILE"),
        }
    }
    fn scene(&self, name: &str) -> bool {
        self.scene.as_deref().is_none_or(|s| s == name)
    }
    pub fn n(&self, n: usize) -> bool {
        self.n.is_none_or(|m| m == n)
    }
    pub fn profile(&self, profile: Profile) -> bool {
        self.profile
            .as_deref()
            .is_none_or(|p| format!("{profile:?}").eq_ignore_ascii_case(p))
    }
}

/// CPU time of this thread (s): on a shared machine it leaves out the time
/// other processes held the core.
pub fn thread_cpu_s() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

fn main() {
    let only = Only::from_env();
    if only.scene("crowd") {
        crowd::run(&only);
    }
    if only.scene("random") {
        random::run(&only);
    }
}
