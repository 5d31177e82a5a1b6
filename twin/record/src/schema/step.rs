//! The twin's per-step messages (`twin.*` schemas, protobuf on the wire:
//! `twin/record/proto/twin/step.proto`): one message per channel per step,
//! per-robot arrays in scene order.
//!
//! Every message carries the step `k` and `time_s = t_k = k dt` (s,
//! simulated). `Serialize` gives them a JSON form for tools.

use std::borrow::Cow;

use serde::Serialize;
pub use twin_core::battery::ChargerState;

/// `twin.RobotState`: the robots' true velocities at `t_k` and whether
/// each was lost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotState<'a> {
    pub step: u64,
    pub time_s: f64,
    /// `[vx_mps, vy_mps, omega_radps]` per robot.
    pub velocities: Cow<'a, [[f64; 3]]>,
    /// Whether a physical robot was lost (stale pose, link down): held at
    /// its last pose and commanded to stop. Always false for virtual ones.
    pub lost: Cow<'a, [bool]>,
}

/// `twin.Commands`: the commands of step `k`, `[v_mps, omega_radps]` unless
/// `raw_kind` says otherwise for `raw`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Commands<'a> {
    pub step: u64,
    pub time_s: f64,
    /// How `raw` is to be read: `unicycle` (`[v_mps, omega_radps]`) or
    /// `single_integrator` (`[u_x_mps, u_y_mps]` of the projection point).
    pub raw_kind: Cow<'a, str>,
    /// The controller's commands as it returned them.
    pub raw: Cow<'a, [[f64; 2]]>,
    /// Nominal unicycle commands `u_hat`.
    pub nominal: Cow<'a, [[f64; 2]]>,
    /// After the safety filter: `u*`.
    pub safe: Cow<'a, [[f64; 2]]>,
    /// After per-wheel clipping: what the motors executed.
    pub applied: Cow<'a, [[f64; 2]]>,
    /// Whether `safe` exceeded the wheel limits.
    pub actuator_exceeded: Cow<'a, [bool]>,
}

/// One constraint of the barrier QP that was active (binding) this step.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ActiveConstraint {
    /// Which row: `pair`, `boundary`, `obstacle`, `speed` or `drive` (wheel
    /// limits).
    pub kind: String,
    /// Robot index (scene order).
    pub i: u32,
    /// The other robot's index (`pair`, the higher one), the wall (`boundary`:
    /// 0 x_max, 1 x_min, 2 y_max, 3 y_min) or the barrier obstacle
    /// (`obstacle`: the scene's obstacles in order, a point or segment each,
    /// polygons one per edge); absent for `speed` and `drive`.
    pub j: Option<u32>,
}

/// `twin.Barrier`: what the safety filter did in step `k`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Barrier<'a> {
    pub step: u64,
    pub time_s: f64,
    /// The filter's status (`pass_through`, `solved`, `non_finite_input`, ...).
    pub status: Cow<'a, str>,
    /// Whether the filter changed the robot's command.
    pub modified: Cow<'a, [bool]>,
    /// Whether the robot was braked to zero.
    pub braked: Cow<'a, [bool]>,
    /// `|u* - u_hat|` at the robot's projection point (m/s).
    pub deviation_mps: Cow<'a, [f64]>,
    /// The constraints that were active (empty until the barrier
    /// certificates report them).
    pub active: Cow<'a, [ActiveConstraint]>,
}

/// What a contact involved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "index")]
pub enum Body {
    /// Robot number `i` (scene order).
    Robot(u32),
    /// A boundary wall.
    Wall,
    /// Obstacle number `k` (scene order).
    Obstacle(u32),
}

/// One contact pair of the step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Contact {
    pub a: Body,
    pub b: Body,
    /// Deepest contact point (arena, m).
    pub point_m: [f64; 2],
    /// Unit normal from `a` to `b`.
    pub normal: [f64; 2],
    /// Total normal impulse of the pair during the step (N s).
    pub impulse_ns: f64,
}

/// `twin.Contacts`: contacts during step `k` (positive impulse only).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contacts<'a> {
    pub step: u64,
    pub time_s: f64,
    pub contacts: Cow<'a, [Contact]>,
    /// Whether each robot touched anything during the step.
    pub in_contact: Cow<'a, [bool]>,
}

/// `twin.Damage`: damage and safety scores up to the end of step `k`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Damage<'a> {
    pub step: u64,
    pub time_s: f64,
    /// Damage of each robot during the step (J).
    pub increment_j: Cow<'a, [f64]>,
    /// `D_i`: each robot's damage so far (J).
    pub damage_j: Cow<'a, [f64]>,
    /// `s_i = 1 - D_i / d_i,max`.
    pub safety_score: Cow<'a, [f64]>,
    /// `D = sum_i D_i` (J).
    pub total_damage_j: f64,
    /// `S = 1 - D / D_max`.
    pub experiment_safety_score: f64,
}

/// `twin.StepChecks`: the end-of-run checks on the state at `t_{k+1}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepChecks {
    pub step: u64,
    pub time_s: f64,
    /// A robot's centre was outside the boundary.
    pub outside_boundaries: bool,
    /// Two robots were too close (the simulator's collision check).
    pub too_close: bool,
    /// A command exceeded the wheel limits.
    pub actuator_limit: bool,
    /// Smallest centre distance of two robots (m); `null` with one robot.
    pub min_pair_distance_m: Option<f64>,
}

/// `twin.StageTimes`: wall-clock seconds of each pipeline stage in step `k`
/// (the only wall-clock data in a log).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub step: u64,
    pub time_s: f64,
    pub sense_s: f64,
    pub control_s: f64,
    pub safety_s: f64,
    pub actuate_s: f64,
    pub physics_s: f64,
    pub score_s: f64,
    pub total_s: f64,
}

/// A power event of one robot during the step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerEventInfo {
    /// Robot index (scene order).
    pub robot: u32,
    /// The robot's status text: `charging`, `charged`, `charging failed`,
    /// `battery warning`, or the twin's `cut off` / `revived`.
    pub text: String,
    /// Terminal voltage then (V).
    pub voltage_v: f64,
}

/// `twin.Battery`: the robots' batteries at `t_{k+1}` (the end of step
/// `k`). Written in step 0, in every step that ends a whole simulated
/// second, and in every step in which a battery reported something: the
/// state changes slowly, and the log stays lean.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Battery<'a> {
    pub step: u64,
    pub time_s: f64,
    /// State of charge in [0, 1].
    pub soc: Cow<'a, [f64]>,
    /// Terminal voltage (V).
    pub voltage_v: Cow<'a, [f64]>,
    /// Battery current (A): positive discharging, negative charging.
    pub current_a: Cow<'a, [f64]>,
    /// The charger's state.
    pub charger: Cow<'a, [ChargerState]>,
    /// The cell is flat: the robot is cut off.
    pub cut_off: Cow<'a, [bool]>,
    /// Reported by a physical robot rather than simulated.
    pub reported: Cow<'a, [bool]>,
    /// What the batteries reported in the step.
    pub events: Cow<'a, [PowerEventInfo]>,
}

impl Battery<'_> {
    /// The same message, owning its arrays.
    #[must_use]
    pub fn into_owned(self) -> Battery<'static> {
        Battery {
            step: self.step,
            time_s: self.time_s,
            soc: own(self.soc),
            voltage_v: own(self.voltage_v),
            current_a: own(self.current_a),
            charger: own(self.charger),
            cut_off: own(self.cut_off),
            reported: own(self.reported),
            events: own(self.events),
        }
    }
}

fn own<T: ToOwned + ?Sized + 'static>(c: Cow<'_, T>) -> Cow<'static, T> {
    Cow::Owned(c.into_owned())
}

impl RobotState<'_> {
    /// The same message, owning its arrays.
    #[must_use]
    pub fn into_owned(self) -> RobotState<'static> {
        RobotState {
            step: self.step,
            time_s: self.time_s,
            velocities: own(self.velocities),
            lost: own(self.lost),
        }
    }
}

impl Commands<'_> {
    /// The same message, owning its arrays.
    #[must_use]
    pub fn into_owned(self) -> Commands<'static> {
        Commands {
            step: self.step,
            time_s: self.time_s,
            raw_kind: own(self.raw_kind),
            raw: own(self.raw),
            nominal: own(self.nominal),
            safe: own(self.safe),
            applied: own(self.applied),
            actuator_exceeded: own(self.actuator_exceeded),
        }
    }
}

impl Barrier<'_> {
    /// The same message, owning its arrays.
    #[must_use]
    pub fn into_owned(self) -> Barrier<'static> {
        Barrier {
            step: self.step,
            time_s: self.time_s,
            status: own(self.status),
            modified: own(self.modified),
            braked: own(self.braked),
            deviation_mps: own(self.deviation_mps),
            active: own(self.active),
        }
    }
}

impl Contacts<'_> {
    /// The same message, owning its arrays.
    #[must_use]
    pub fn into_owned(self) -> Contacts<'static> {
        Contacts {
            step: self.step,
            time_s: self.time_s,
            contacts: own(self.contacts),
            in_contact: own(self.in_contact),
        }
    }
}

impl Damage<'_> {
    /// The same message, owning its arrays.
    #[must_use]
    pub fn into_owned(self) -> Damage<'static> {
        Damage {
            step: self.step,
            time_s: self.time_s,
            increment_j: own(self.increment_j),
            damage_j: own(self.damage_j),
            safety_score: own(self.safety_score),
            total_damage_j: self.total_damage_j,
            experiment_safety_score: self.experiment_safety_score,
        }
    }
}
