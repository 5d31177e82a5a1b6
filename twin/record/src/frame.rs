//! One step of a run as the log holds it: [`StepMessages`] (the messages
//! of one step, as written) and [`Frame`] (the same, typed for users: poses
//! as `[x_m, y_m, theta_rad]`).
//!
//! The live path (`StepRecord -> StepMessages -> Frame`) and the reading
//! path (`bytes -> StepMessages -> Frame`) meet in [`Frame::from_messages`],
//! so that what a recorder sees during a run equals what it sees replaying
//! the log (JSON numbers round-trip exactly).

use std::borrow::Cow;

use twin_core::control::CommandKind;
use twin_core::pipeline::StepRecord;
use twin_core::world;

use crate::error::ReadError;
use crate::schema::{
    ActiveConstraint, Barrier, Battery, Body, Commands, Contact, Contacts, Damage, FRAME_ID, Pose,
    PosesInFrame, PowerEventInfo, RobotState, RunInfo, StageTimes, StepChecks, Time,
};

/// The messages of one step, one per per-step channel.
#[derive(Debug, Clone, PartialEq)]
pub struct StepMessages<'a> {
    /// Step `k`: every message's MCAP sequence.
    pub step: u64,
    /// `t_k` (ns): every message's log time.
    pub log_time_ns: u64,
    pub true_poses: PosesInFrame<'a>,
    pub observed_poses: PosesInFrame<'a>,
    pub state: RobotState<'a>,
    pub commands: Commands<'a>,
    pub barrier: Barrier<'a>,
    pub contacts: Contacts<'a>,
    pub damage: Damage<'a>,
    pub checks: StepChecks,
    /// Absent from logs written without stage timings.
    pub stage_times: Option<StageTimes>,
    /// The batteries, in the steps that have them (see [`Battery`]).
    pub battery: Option<Battery<'a>>,
}

/// Whether step `k` of a run with time step `dt_s` writes `/twin/battery`:
/// step 0, every step that ends a whole simulated second, and steps with
/// power events.
#[must_use]
pub fn battery_step(k: u64, dt_s: f64, events: bool) -> bool {
    let per_second = (1.0 / dt_s).round().max(1.0) as u64;
    k == 0 || events || (k + 1).is_multiple_of(per_second)
}

fn body(b: world::Body) -> Body {
    match b {
        world::Body::Robot(i) => Body::Robot(i as u32),
        world::Body::Wall => Body::Wall,
        world::Body::Obstacle(k) => Body::Obstacle(k as u32),
    }
}

fn poses(timestamp: Time, p: &[[f64; 3]]) -> PosesInFrame<'static> {
    PosesInFrame {
        timestamp,
        frame_id: Cow::Borrowed(FRAME_ID),
        poses: Cow::Owned(p.iter().copied().map(Pose::planar).collect()),
    }
}

impl<'a> StepMessages<'a> {
    /// The messages of `record`, a step of the run `info` describes
    /// (borrowing the record's arrays).
    #[must_use]
    pub fn from_record(record: &'a StepRecord, info: &RunInfo) -> Self {
        let r = record;
        let (step, time_s) = (r.step, r.time_s);
        let log_time_ns = info.step_time_ns(step);
        let timestamp = Time::from_ns(log_time_ns);
        // The scores, as `twin_core::score::SafetyScores` computes them.
        let thresholds = &info.damage;
        let total_damage_j: f64 = r.damage_j.iter().sum();
        let safety_score = r
            .damage_j
            .iter()
            .zip(&thresholds.robot_d_max_j)
            .map(|(d, max)| 1.0 - d / max)
            .collect();
        let st = r.stage_time_s;
        let battery = (!r.battery.is_empty()
            && battery_step(step, info.dt_s, !r.power_events.is_empty()))
        .then(|| Battery {
            step,
            time_s,
            soc: Cow::Owned(r.battery.iter().map(|b| b.soc).collect()),
            voltage_v: Cow::Owned(r.battery.iter().map(|b| b.voltage_v).collect()),
            current_a: Cow::Owned(r.battery.iter().map(|b| b.current_a).collect()),
            charger: Cow::Owned(r.battery.iter().map(|b| b.charger).collect()),
            cut_off: Cow::Owned(r.battery.iter().map(|b| b.cut_off).collect()),
            reported: Cow::Owned(r.battery.iter().map(|b| b.reported).collect()),
            events: Cow::Owned(
                r.power_events
                    .iter()
                    .map(|e| PowerEventInfo {
                        robot: e.robot as u32,
                        text: e.kind.text().to_string(),
                        voltage_v: e.voltage_v,
                    })
                    .collect(),
            ),
        });
        Self {
            step,
            log_time_ns,
            true_poses: poses(timestamp, &r.true_poses),
            observed_poses: poses(timestamp, &r.observed_poses),
            state: RobotState {
                step,
                time_s,
                velocities: Cow::Borrowed(&r.velocities),
                lost: Cow::Borrowed(&r.lost),
            },
            commands: Commands {
                step,
                time_s,
                raw_kind: Cow::Borrowed(match r.nominal_kind {
                    Some(CommandKind::SingleIntegrator) => "single_integrator",
                    Some(CommandKind::Unicycle) | None => "unicycle",
                }),
                raw: Cow::Borrowed(&r.raw_commands),
                nominal: Cow::Borrowed(&r.nominal),
                safe: Cow::Borrowed(&r.safe),
                applied: Cow::Borrowed(&r.applied),
                actuator_exceeded: Cow::Borrowed(&r.actuator_exceeded),
            },
            barrier: Barrier {
                step,
                time_s,
                status: Cow::Borrowed(r.safety_status.name()),
                modified: Cow::Borrowed(&r.modified),
                braked: Cow::Borrowed(&r.braked),
                deviation_mps: Cow::Borrowed(&r.deviation_mps),
                active: Cow::Owned(
                    r.active_constraints
                        .iter()
                        .map(|a| ActiveConstraint {
                            kind: a.kind.name().to_owned(),
                            i: a.robot as u32,
                            j: a.other.map(|o| o as u32),
                        })
                        .collect(),
                ),
            },
            contacts: Contacts {
                step,
                time_s,
                contacts: Cow::Owned(
                    r.contacts
                        .iter()
                        .map(|c| Contact {
                            a: body(c.a),
                            b: body(c.b),
                            point_m: c.point_m,
                            normal: c.normal,
                            impulse_ns: c.impulse_ns,
                        })
                        .collect(),
                ),
                in_contact: Cow::Borrowed(&r.in_contact),
            },
            damage: Damage {
                step,
                time_s,
                increment_j: Cow::Borrowed(&r.damage_increment_j),
                damage_j: Cow::Borrowed(&r.damage_j),
                safety_score: Cow::Owned(safety_score),
                total_damage_j,
                experiment_safety_score: 1.0 - total_damage_j / thresholds.d_max_j,
            },
            checks: StepChecks {
                step,
                time_s,
                outside_boundaries: r.violations.outside_boundaries,
                too_close: r.violations.too_close,
                actuator_limit: r.violations.actuator_limit,
                min_pair_distance_m: r.min_pair_distance_m,
            },
            stage_times: Some(StageTimes {
                step,
                time_s,
                sense_s: st.sense,
                control_s: st.control,
                safety_s: st.safety,
                actuate_s: st.actuate,
                physics_s: st.physics,
                score_s: st.score,
                total_s: st.total(),
            }),
            battery,
        }
    }
}

/// One step of a run, typed: what the reader yields and what the rerun
/// recordings are made from. Per-robot arrays are in scene order (index
/// `i` is `RunInfo::robots[i]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame<'a> {
    /// Step `k`, from 0.
    pub step: u64,
    /// `t_k = k dt` (s, simulated).
    pub time_s: f64,
    /// True poses `[x_m, y_m, theta_rad]` at `t_k` (headings in `(-pi, pi]`).
    pub true_poses: Vec<[f64; 3]>,
    /// What the camera reported at `t_k` (what control and safety saw).
    pub observed_poses: Vec<[f64; 3]>,
    /// True velocities `[vx_mps, vy_mps, omega_radps]` at `t_k`.
    pub velocities: Cow<'a, [[f64; 3]]>,
    /// Whether each (physical) robot was lost.
    pub lost: Cow<'a, [bool]>,
    /// Raw, nominal, safe and applied commands.
    pub commands: Commands<'a>,
    /// The safety filter: status, modified, braked, `|u* - u_hat|`, active
    /// constraints.
    pub barrier: Barrier<'a>,
    /// Contact pairs with points and impulses.
    pub contacts: Contacts<'a>,
    /// Damage increments, totals and scores.
    pub damage: Damage<'a>,
    /// The checks on the state at `t_{k+1}`.
    pub checks: StepChecks,
    /// Wall-clock time per stage (absent if the log has none).
    pub stage_times: Option<StageTimes>,
    /// The robots' batteries at `t_{k+1}`, in the steps that log them
    /// (step 0, each whole simulated second, power events); `None` in the
    /// others and in runs without batteries.
    pub battery: Option<Battery<'a>>,
}

impl<'a> Frame<'a> {
    /// The frame of one step's messages.
    #[must_use]
    pub fn from_messages(m: StepMessages<'a>) -> Self {
        Self {
            step: m.step,
            time_s: m.commands.time_s,
            true_poses: m.true_poses.planar(),
            observed_poses: m.observed_poses.planar(),
            velocities: m.state.velocities,
            lost: m.state.lost,
            commands: m.commands,
            barrier: m.barrier,
            contacts: m.contacts,
            damage: m.damage,
            checks: m.checks,
            stage_times: m.stage_times,
            battery: m.battery,
        }
    }

    /// The same frame, owning its arrays (to keep it past its record).
    #[must_use]
    pub fn into_owned(self) -> Frame<'static> {
        Frame {
            step: self.step,
            time_s: self.time_s,
            true_poses: self.true_poses,
            observed_poses: self.observed_poses,
            velocities: Cow::Owned(self.velocities.into_owned()),
            lost: Cow::Owned(self.lost.into_owned()),
            commands: self.commands.into_owned(),
            barrier: self.barrier.into_owned(),
            contacts: self.contacts.into_owned(),
            damage: self.damage.into_owned(),
            checks: self.checks,
            stage_times: self.stage_times,
            battery: self.battery.map(Battery::into_owned),
        }
    }

    /// The frame of a live step record (borrowing it).
    #[must_use]
    pub fn from_record(record: &'a StepRecord, info: &RunInfo) -> Self {
        Self::from_messages(StepMessages::from_record(record, info))
    }
}

/// Checks that every per-robot array of `m` has `n` entries and that
/// indices name robots and obstacles of the run.
pub(crate) fn validate(m: &StepMessages<'_>, info: &RunInfo) -> Result<(), ReadError> {
    let n = info.robots.len();
    let k = m.step;
    let check = |topic: &str, field: &str, len: usize| {
        if len == n {
            Ok(())
        } else {
            Err(ReadError::Inconsistent {
                step: Some(k),
                what: format!("{topic} `{field}` has {len} entries for {n} robots"),
            })
        }
    };
    check("/twin/poses/true", "poses", m.true_poses.poses.len())?;
    check(
        "/twin/poses/observed",
        "poses",
        m.observed_poses.poses.len(),
    )?;
    check("/twin/state", "velocities", m.state.velocities.len())?;
    check("/twin/state", "lost", m.state.lost.len())?;
    let c = &m.commands;
    check("/twin/commands", "raw", c.raw.len())?;
    check("/twin/commands", "nominal", c.nominal.len())?;
    check("/twin/commands", "safe", c.safe.len())?;
    check("/twin/commands", "applied", c.applied.len())?;
    check(
        "/twin/commands",
        "actuator_exceeded",
        c.actuator_exceeded.len(),
    )?;
    let b = &m.barrier;
    check("/twin/barrier", "modified", b.modified.len())?;
    check("/twin/barrier", "braked", b.braked.len())?;
    check("/twin/barrier", "deviation_mps", b.deviation_mps.len())?;
    check("/twin/contacts", "in_contact", m.contacts.in_contact.len())?;
    let d = &m.damage;
    check("/twin/damage", "increment_j", d.increment_j.len())?;
    check("/twin/damage", "damage_j", d.damage_j.len())?;
    check("/twin/damage", "safety_score", d.safety_score.len())?;
    if let Some(b) = &m.battery {
        check("/twin/battery", "soc", b.soc.len())?;
        check("/twin/battery", "voltage_v", b.voltage_v.len())?;
        check("/twin/battery", "current_a", b.current_a.len())?;
        check("/twin/battery", "charger", b.charger.len())?;
        check("/twin/battery", "cut_off", b.cut_off.len())?;
        check("/twin/battery", "reported", b.reported.len())?;
        if let Some(e) = b.events.iter().find(|e| e.robot as usize >= n) {
            return Err(ReadError::Inconsistent {
                step: Some(k),
                what: format!(
                    "/twin/battery `events` names robot index {} of {n}",
                    e.robot
                ),
            });
        }
    }
    let bad = |what: String| ReadError::Inconsistent {
        step: Some(k),
        what,
    };
    let body_ok = |b: &Body| match b {
        Body::Robot(i) => (*i as usize) < n,
        Body::Wall => true,
        Body::Obstacle(o) => (*o as usize) < info.obstacles.len(),
    };
    for c in m.contacts.contacts.iter() {
        if !body_ok(&c.a) || !body_ok(&c.b) {
            return Err(bad(format!(
                "/twin/contacts names a body that is not in the run: {:?} - {:?}",
                c.a, c.b
            )));
        }
    }
    for a in m.barrier.active.iter() {
        if a.i as usize >= n {
            return Err(bad(format!(
                "/twin/barrier `active` names robot index {} of {n}",
                a.i
            )));
        }
    }
    Ok(())
}
