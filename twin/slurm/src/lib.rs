//! The twin on Slurm: sharded Monte Carlo verifications and sweeps as
//! Slurm job arrays, with results identical to one machine's.
//!
//! A verification of `R` runs in `N` shards is one job array of `N` tasks;
//! task `K` runs `twin verify <input> --runs R --shard K/N` (the runs
//! `K R / N .. (K + 1) R / N`, with the seeds one machine gives them) and
//! writes `shard-K-of-N.json`. The driver writes the sbatch script (every
//! line explained, for users to keep and edit), submits it with
//! `sbatch --array`, follows the tasks (their outputs often, `squeue`, and
//! `sacct` where the cluster keeps accounting, less often), resubmits
//! tasks that failed or were lost a bounded number of times, and merges
//! the shards ([`twin_core::verify::shard::merge`]).
//!
//! There is no cluster layer of our own: Slurm schedules, the file system
//! carries the shards back.
//!
//! # Layout
//! - [`scheduler`]: the [`Scheduler`] the driver needs (submit, list,
//!   accounting, cancel) and [`Slurm`], through its commands.
//! - [`script`]: the sbatch script of an array ([`BatchScript`]).
//! - [`driver`]: [`run_array`]: follow an array to its end, with bounded
//!   resubmission; time injected ([`Clock`]).
//! - [`verify`]: a twin verification on Slurm ([`VerifyJob`],
//!   [`verify()`], [`submit`]), returning the merged [`Verification`](twin_core::verify::Verification).
//! - [`run`]: one twin command (`twin run`) as a job of one task, its exit
//!   status kept ([`CommandJob`], [`run_command`]).
//!
//! # Calling it from a service
//! ```no_run
//! use twin_slurm::{FollowOptions, Resources, Slurm, SystemClock, VerifyJob};
//! let job = VerifyJob {
//!     twin: "/opt/twin/bin/twin".into(),
//!     input: "/shared/exp/scene.toml".into(),
//!     name: "scene".into(),
//!     runs: 1000,
//!     shards: 40,
//!     barriers: false,
//!     args: vec![],
//!     expect: None,
//!     out: "/shared/exp/out".into(),
//!     workdir: "/shared/exp".into(),
//!     resources: Resources { cpus_per_task: 4, ..Resources::default() },
//! };
//! let (verification, report) = twin_slurm::verify(
//!     &job, &Slurm::new(), &SystemClock::default(), &FollowOptions::default(), &mut |_| {},
//! )?;
//! # Ok::<(), twin_slurm::VerifyError>(())
//! ```

pub mod driver;
pub mod run;
pub mod scheduler;
pub mod script;
pub mod verify;

pub use driver::{
    Clock, DriverError, Event, FollowOptions, Output, Outputs, Progress, Report, SystemClock,
    exit_status, run_array,
};
pub use run::{CommandError, CommandJob, Finished, run_command};
pub use scheduler::{JobId, Scheduler, SchedulerError, Slurm, TaskRecord, TaskState};
pub use script::{Arg, BatchScript, Resources};
pub use verify::{VerifyError, VerifyJob, default_shards, submit, verify};
