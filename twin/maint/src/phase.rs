//! Running a maintenance phase on any [`Twin`]: a [`PhaseController`] gives
//! each step's commands from the camera's view until it is done, and the
//! twin runs them through its whole pipeline (barrier certificates, wheel
//! limits, gap, contacts, batteries), one step at a time.
//!
//! This is how the script runner and the submission service would drive
//! robots from the chargers before a script, and back after it, on the same
//! twin the script runs on (see the crate docs).

use twin_core::control::{Commands, Observation};
use twin_core::pipeline::{SafetyLayer, StepOptions, StepRecord, Twin};

/// What a phase controller says about a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhaseStep {
    /// Run the step with the commands given.
    Drive,
    /// The phase is over (no step is run).
    Done,
}

/// A phase's commands, one per robot of the twin (scene order).
pub trait PhaseController {
    /// Fills `out` (resized to the robots) with `[v_mps, omega_radps]` for
    /// the step `obs` observes, or says the phase is over.
    fn command(&mut self, obs: &Observation<'_>, out: &mut Vec<[f64; 2]>) -> PhaseStep;

    /// Robot `i` drops out (it froze, or its battery went flat): command
    /// it still and do not wait for it.
    fn release(&mut self, _robot: usize) {}
}

/// How a phase ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseRun {
    /// Steps run.
    pub steps: u64,
    /// The controller said it was done (false: it ran out of steps).
    pub done: bool,
}

/// Runs `controller` on `twin` for at most `max_steps` steps, handing every
/// step's record to `on_step`. The steps are counted as iterations but not
/// checked by the end-of-run checks, as the testbed's simulator treats its
/// drive-in (`checked: false, counted: true`), under the testbed's own
/// barrier certificates, as between experiments ([`SafetyLayer::Testbed`]).
pub fn run_phase(
    twin: &mut Twin,
    controller: &mut dyn PhaseController,
    max_steps: u64,
    on_step: &mut dyn FnMut(&StepRecord),
) -> PhaseRun {
    let options = StepOptions {
        checked: false,
        counted: true,
        control_time_s: 0.0,
        safety: SafetyLayer::Testbed,
    };
    let mut commands = Vec::new();
    for steps in 0..max_steps {
        let obs = twin.observe();
        if controller.command(&obs, &mut commands) == PhaseStep::Done {
            return PhaseRun { steps, done: true };
        }
        let record = twin.step_with(Commands::unicycle(commands.clone()), options);
        on_step(record);
    }
    PhaseRun {
        steps: max_steps,
        done: false,
    }
}

/// A controller that keeps every robot still: for waiting a few steps (to
/// let a docked robot's charger report).
#[derive(Debug, Clone, Copy, Default)]
pub struct Hold {
    /// Steps left.
    pub steps: u64,
}

impl PhaseController for Hold {
    fn command(&mut self, obs: &Observation<'_>, out: &mut Vec<[f64; 2]>) -> PhaseStep {
        if self.steps == 0 {
            return PhaseStep::Done;
        }
        self.steps -= 1;
        out.clear();
        out.resize(obs.poses.len(), [0.0, 0.0]);
        PhaseStep::Drive
    }
}
