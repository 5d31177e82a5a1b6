//! The per-step messages to and from their protobuf types (generated from
//! `proto/` at build time). Every conversion names all the fields of both
//! sides (struct literals and patterns without `..`), so a field added to
//! the `.proto` or to a [`crate::schema`] type and not carried across does
//! not compile.

use std::borrow::Cow;

use prost::Message;

use super::pb::foxglove as fpb;
use super::pb::twin as pb;
use crate::schema::{
    ActiveConstraint, Barrier, Battery, Body, ChargerState, Commands, Contact, Contacts, Damage,
    Pose, PosesInFrame, PowerEventInfo, Quaternion, RobotState, StageTimes, StepChecks, Time,
    Vector3,
};

/// A malformed protobuf message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct WireError(pub String);

fn bad(what: String) -> WireError {
    WireError(what)
}

/// `M` from `buf`, or what was wrong with it.
fn parse<M: Message + Default>(buf: &[u8]) -> Result<M, WireError> {
    M::decode(buf).map_err(|e| bad(e.to_string()))
}

/// Appends `m` to `buf` (a `Vec` grows as needed: cannot fail).
fn put(buf: &mut Vec<u8>, m: &impl Message) {
    m.encode(buf).expect("a Vec<u8> has room for any message");
}

/// `[[f64; N]]` from a flat array.
fn groups<const N: usize>(name: &str, flat: &[f64]) -> Result<Cow<'static, [[f64; N]]>, WireError> {
    if flat.len() % N != 0 {
        return Err(bad(format!(
            "`{name}` has {} entries, not a multiple of {N}",
            flat.len()
        )));
    }
    Ok(Cow::Owned(
        flat.chunks_exact(N)
            .map(|c| std::array::from_fn(|i| c[i]))
            .collect(),
    ))
}

pub fn encode_poses(buf: &mut Vec<u8>, m: &PosesInFrame<'_>) {
    let PosesInFrame {
        timestamp: Time { sec, nsec },
        frame_id,
        poses,
    } = m;
    let poses = poses
        .iter()
        .map(|p| {
            let Pose {
                position: Vector3 { x, y, z },
                orientation: q,
            } = *p;
            let Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            } = q;
            fpb::Pose {
                position: Some(fpb::Vector3 { x, y, z }),
                orientation: Some(fpb::Quaternion {
                    x: qx,
                    y: qy,
                    z: qz,
                    w: qw,
                }),
            }
        })
        .collect();
    put(
        buf,
        &fpb::PosesInFrame {
            timestamp: Some(prost_types::Timestamp {
                seconds: i64::from(*sec),
                // below 1e9
                nanos: *nsec as i32,
            }),
            frame_id: frame_id.to_string(),
            poses,
        },
    );
}

pub fn decode_poses(buf: &[u8]) -> Result<PosesInFrame<'static>, WireError> {
    let fpb::PosesInFrame {
        timestamp,
        frame_id,
        poses,
    } = parse(buf)?;
    let prost_types::Timestamp { seconds, nanos } = timestamp.unwrap_or_default();
    let timestamp = Time {
        sec: u32::try_from(seconds).map_err(|_| bad(format!("seconds {seconds} out of range")))?,
        nsec: u32::try_from(nanos).map_err(|_| bad(format!("nanos {nanos} out of range")))?,
    };
    let poses = poses
        .into_iter()
        .map(
            |fpb::Pose {
                 position,
                 orientation,
             }| {
                let fpb::Vector3 { x, y, z } = position.unwrap_or_default();
                let fpb::Quaternion {
                    x: qx,
                    y: qy,
                    z: qz,
                    w: qw,
                } = orientation.unwrap_or_default();
                Pose {
                    position: Vector3 { x, y, z },
                    orientation: Quaternion {
                        x: qx,
                        y: qy,
                        z: qz,
                        w: qw,
                    },
                }
            },
        )
        .collect::<Vec<_>>();
    Ok(PosesInFrame {
        timestamp,
        frame_id: Cow::Owned(frame_id),
        poses: Cow::Owned(poses),
    })
}

pub fn encode_state(buf: &mut Vec<u8>, m: &RobotState<'_>) {
    let RobotState {
        step,
        time_s,
        velocities,
        lost,
    } = m;
    put(
        buf,
        &pb::RobotState {
            step: *step,
            time_s: *time_s,
            velocities: velocities.as_flattened().to_vec(),
            lost: lost.to_vec(),
        },
    );
}

pub fn decode_state(buf: &[u8]) -> Result<RobotState<'static>, WireError> {
    let pb::RobotState {
        step,
        time_s,
        velocities,
        lost,
    } = parse(buf)?;
    Ok(RobotState {
        step,
        time_s,
        velocities: groups("velocities", &velocities)?,
        lost: Cow::Owned(lost),
    })
}

/// Whether `a` and `b` hold the same bits (NaN included).
fn same_bits(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits())
}

pub fn encode_commands(buf: &mut Vec<u8>, m: &Commands<'_>) {
    let Commands {
        step,
        time_s,
        raw_kind,
        raw,
        nominal,
        safe,
        applied,
        actuator_exceeded,
    } = m;
    put(
        buf,
        &pb::Commands {
            step: *step,
            time_s: *time_s,
            raw_kind: raw_kind.to_string(),
            // left out when it is `nominal` bit for bit (unicycle
            // controllers): the reader puts it back
            raw: if same_bits(raw, nominal) {
                Vec::new()
            } else {
                raw.as_flattened().to_vec()
            },
            nominal: nominal.as_flattened().to_vec(),
            safe: safe.as_flattened().to_vec(),
            applied: applied.as_flattened().to_vec(),
            actuator_exceeded: actuator_exceeded.to_vec(),
        },
    );
}

pub fn decode_commands(buf: &[u8]) -> Result<Commands<'static>, WireError> {
    let pb::Commands {
        step,
        time_s,
        raw_kind,
        raw,
        nominal,
        safe,
        applied,
        actuator_exceeded,
    } = parse(buf)?;
    let raw = if raw.is_empty() { &nominal } else { &raw };
    Ok(Commands {
        step,
        time_s,
        raw_kind: Cow::Owned(raw_kind),
        raw: groups("raw", raw)?,
        nominal: groups("nominal", &nominal)?,
        safe: groups("safe", &safe)?,
        applied: groups("applied", &applied)?,
        actuator_exceeded: Cow::Owned(actuator_exceeded),
    })
}

pub fn encode_barrier(buf: &mut Vec<u8>, m: &Barrier<'_>) {
    let Barrier {
        step,
        time_s,
        status,
        modified,
        braked,
        deviation_mps,
        active,
    } = m;
    let active = active
        .iter()
        .map(|ActiveConstraint { kind, i, j }| pb::ActiveConstraint {
            kind: kind.clone(),
            i: *i,
            // -1: none (speed, drive)
            j: j.map_or(-1, |j| i32::try_from(j).unwrap_or(i32::MAX)),
        })
        .collect();
    put(
        buf,
        &pb::Barrier {
            step: *step,
            time_s: *time_s,
            status: status.to_string(),
            modified: modified.to_vec(),
            braked: braked.to_vec(),
            deviation_mps: deviation_mps.to_vec(),
            active,
        },
    );
}

pub fn decode_barrier(buf: &[u8]) -> Result<Barrier<'static>, WireError> {
    let pb::Barrier {
        step,
        time_s,
        status,
        modified,
        braked,
        deviation_mps,
        active,
    } = parse(buf)?;
    let active = active
        .into_iter()
        .map(|pb::ActiveConstraint { kind, i, j }| ActiveConstraint {
            kind,
            i,
            j: u32::try_from(j).ok(),
        })
        .collect::<Vec<_>>();
    Ok(Barrier {
        step,
        time_s,
        status: Cow::Owned(status),
        modified: Cow::Owned(modified),
        braked: Cow::Owned(braked),
        deviation_mps: Cow::Owned(deviation_mps),
        active: Cow::Owned(active),
    })
}

/// `(kind, index)` of a body on the wire.
fn body_fields(b: Body) -> (pb::BodyKind, u32) {
    match b {
        Body::Robot(i) => (pb::BodyKind::Robot, i),
        Body::Wall => (pb::BodyKind::Wall, 0),
        Body::Obstacle(k) => (pb::BodyKind::Obstacle, k),
    }
}

fn body_of(kind: i32, index: u32) -> Result<Body, WireError> {
    Ok(
        match pb::BodyKind::try_from(kind).map_err(|_| bad(format!("unknown body kind {kind}")))? {
            pb::BodyKind::Robot => Body::Robot(index),
            pb::BodyKind::Wall => Body::Wall,
            pb::BodyKind::Obstacle => Body::Obstacle(index),
        },
    )
}

pub fn encode_contacts(buf: &mut Vec<u8>, m: &Contacts<'_>) {
    let Contacts {
        step,
        time_s,
        contacts,
        in_contact,
    } = m;
    let contacts = contacts
        .iter()
        .map(
            |&Contact {
                 a,
                 b,
                 point_m,
                 normal,
                 impulse_ns,
             }| {
                let ((a_kind, a_index), (b_kind, b_index)) = (body_fields(a), body_fields(b));
                pb::Contact {
                    a_kind: a_kind.into(),
                    a_index,
                    b_kind: b_kind.into(),
                    b_index,
                    point_x_m: point_m[0],
                    point_y_m: point_m[1],
                    normal_x: normal[0],
                    normal_y: normal[1],
                    impulse_ns,
                }
            },
        )
        .collect();
    put(
        buf,
        &pb::Contacts {
            step: *step,
            time_s: *time_s,
            contacts,
            in_contact: in_contact.to_vec(),
        },
    );
}

pub fn decode_contacts(buf: &[u8]) -> Result<Contacts<'static>, WireError> {
    let pb::Contacts {
        step,
        time_s,
        contacts,
        in_contact,
    } = parse(buf)?;
    let contacts = contacts
        .into_iter()
        .map(
            |pb::Contact {
                 a_kind,
                 a_index,
                 b_kind,
                 b_index,
                 point_x_m,
                 point_y_m,
                 normal_x,
                 normal_y,
                 impulse_ns,
             }| {
                Ok(Contact {
                    a: body_of(a_kind, a_index)?,
                    b: body_of(b_kind, b_index)?,
                    point_m: [point_x_m, point_y_m],
                    normal: [normal_x, normal_y],
                    impulse_ns,
                })
            },
        )
        .collect::<Result<Vec<_>, WireError>>()?;
    Ok(Contacts {
        step,
        time_s,
        contacts: Cow::Owned(contacts),
        in_contact: Cow::Owned(in_contact),
    })
}

pub fn encode_damage(buf: &mut Vec<u8>, m: &Damage<'_>) {
    let Damage {
        step,
        time_s,
        increment_j,
        damage_j,
        safety_score,
        total_damage_j,
        experiment_safety_score,
    } = m;
    put(
        buf,
        &pb::Damage {
            step: *step,
            time_s: *time_s,
            increment_j: increment_j.to_vec(),
            damage_j: damage_j.to_vec(),
            safety_score: safety_score.to_vec(),
            total_damage_j: *total_damage_j,
            experiment_safety_score: *experiment_safety_score,
        },
    );
}

pub fn decode_damage(buf: &[u8]) -> Result<Damage<'static>, WireError> {
    let pb::Damage {
        step,
        time_s,
        increment_j,
        damage_j,
        safety_score,
        total_damage_j,
        experiment_safety_score,
    } = parse(buf)?;
    Ok(Damage {
        step,
        time_s,
        increment_j: Cow::Owned(increment_j),
        damage_j: Cow::Owned(damage_j),
        safety_score: Cow::Owned(safety_score),
        total_damage_j,
        experiment_safety_score,
    })
}

pub fn encode_checks(buf: &mut Vec<u8>, m: &StepChecks) {
    let &StepChecks {
        step,
        time_s,
        outside_boundaries,
        too_close,
        actuator_limit,
        min_pair_distance_m,
    } = m;
    put(
        buf,
        &pb::StepChecks {
            step,
            time_s,
            outside_boundaries,
            too_close,
            actuator_limit,
            // NaN: fewer than two robots
            min_pair_distance_m: min_pair_distance_m.unwrap_or(f64::NAN),
        },
    );
}

pub fn decode_checks(buf: &[u8]) -> Result<StepChecks, WireError> {
    let pb::StepChecks {
        step,
        time_s,
        outside_boundaries,
        too_close,
        actuator_limit,
        min_pair_distance_m,
    } = parse(buf)?;
    Ok(StepChecks {
        step,
        time_s,
        outside_boundaries,
        too_close,
        actuator_limit,
        min_pair_distance_m: Some(min_pair_distance_m).filter(|d| !d.is_nan()),
    })
}

/// `From` both ways between a schema type and its generated type that has
/// the same fields (`StageTimes`), listed once (all of them: a field missing
/// on either side does not compile).
macro_rules! same_fields {
    ($ours:ident, $theirs:path, $($f:ident),+ $(,)?) => {
        impl From<&$ours> for $theirs {
            fn from(m: &$ours) -> Self {
                let &$ours { $($f),+ } = m;
                Self { $($f),+ }
            }
        }
        impl From<$theirs> for $ours {
            fn from(m: $theirs) -> Self {
                let $theirs { $($f),+ } = m;
                Self { $($f),+ }
            }
        }
    };
}

same_fields!(
    StageTimes,
    pb::StageTimes,
    step,
    time_s,
    sense_s,
    control_s,
    safety_s,
    actuate_s,
    physics_s,
    score_s,
    total_s,
);

pub fn encode_stage_times(buf: &mut Vec<u8>, m: &StageTimes) {
    put(buf, &pb::StageTimes::from(m));
}

pub fn decode_stage_times(buf: &[u8]) -> Result<StageTimes, WireError> {
    parse::<pb::StageTimes>(buf).map(StageTimes::from)
}

fn charger_code(c: ChargerState) -> pb::ChargerState {
    match c {
        ChargerState::Unplugged => pb::ChargerState::Unplugged,
        ChargerState::Charging => pb::ChargerState::Charging,
        ChargerState::Charged => pb::ChargerState::Charged,
        ChargerState::Fault => pb::ChargerState::Fault,
    }
}

fn charger_of(code: i32) -> Result<ChargerState, WireError> {
    Ok(
        match pb::ChargerState::try_from(code)
            .map_err(|_| bad(format!("unknown charger state {code}")))?
        {
            pb::ChargerState::Unplugged => ChargerState::Unplugged,
            pb::ChargerState::Charging => ChargerState::Charging,
            pb::ChargerState::Charged => ChargerState::Charged,
            pb::ChargerState::Fault => ChargerState::Fault,
        },
    )
}

pub fn encode_battery(buf: &mut Vec<u8>, m: &Battery<'_>) {
    let Battery {
        step,
        time_s,
        soc,
        voltage_v,
        current_a,
        charger,
        cut_off,
        reported,
        events,
    } = m;
    let events = events
        .iter()
        .map(
            |PowerEventInfo {
                 robot,
                 text,
                 voltage_v,
             }| pb::PowerEvent {
                robot: *robot,
                text: text.clone(),
                voltage_v: *voltage_v,
            },
        )
        .collect();
    put(
        buf,
        &pb::Battery {
            step: *step,
            time_s: *time_s,
            soc: soc.to_vec(),
            voltage_v: voltage_v.to_vec(),
            current_a: current_a.to_vec(),
            charger: charger.iter().map(|c| charger_code(*c).into()).collect(),
            cut_off: cut_off.to_vec(),
            reported: reported.to_vec(),
            events,
        },
    );
}

pub fn decode_battery(buf: &[u8]) -> Result<Battery<'static>, WireError> {
    let pb::Battery {
        step,
        time_s,
        soc,
        voltage_v,
        current_a,
        charger,
        cut_off,
        reported,
        events,
    } = parse(buf)?;
    let charger = charger
        .into_iter()
        .map(charger_of)
        .collect::<Result<Vec<_>, _>>()?;
    let events = events
        .into_iter()
        .map(
            |pb::PowerEvent {
                 robot,
                 text,
                 voltage_v,
             }| PowerEventInfo {
                robot,
                text,
                voltage_v,
            },
        )
        .collect::<Vec<_>>();
    Ok(Battery {
        step,
        time_s,
        soc: Cow::Owned(soc),
        voltage_v: Cow::Owned(voltage_v),
        current_a: Cow::Owned(current_a),
        charger: Cow::Owned(charger),
        cut_off: Cow::Owned(cut_off),
        reported: Cow::Owned(reported),
        events: Cow::Owned(events),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<T, E: Fn(&mut Vec<u8>, &T), D: Fn(&[u8]) -> Result<T, WireError>>(
        m: &T,
        encode: E,
        decode: D,
    ) -> (T, Vec<u8>) {
        let mut buf = Vec::new();
        encode(&mut buf, m);
        (decode(&buf).unwrap(), buf)
    }

    #[test]
    fn what_the_wire_cannot_hold_directly_reads_back() {
        // a missing `j`, every body kind, every charger state, no pair distance
        let barrier = Barrier {
            step: 3,
            time_s: 0.1,
            status: "solved".into(),
            modified: vec![true, false].into(),
            braked: vec![false, true].into(),
            deviation_mps: vec![0.5, 0.0].into(),
            active: vec![
                ActiveConstraint {
                    kind: "pair".into(),
                    i: 0,
                    j: Some(1),
                },
                ActiveConstraint {
                    kind: "speed".into(),
                    i: 1,
                    j: None,
                },
            ]
            .into(),
        };
        assert_eq!(
            round_trip(&barrier, encode_barrier, decode_barrier).0,
            barrier
        );
        let contact = |a, b| Contact {
            a,
            b,
            point_m: [0.25, -0.5],
            normal: [0.0, 1.0],
            impulse_ns: 1e-3,
        };
        let contacts = Contacts {
            step: 7,
            time_s: 0.2,
            contacts: vec![
                contact(Body::Robot(0), Body::Robot(2)),
                contact(Body::Robot(1), Body::Wall),
                contact(Body::Robot(2), Body::Obstacle(4)),
            ]
            .into(),
            in_contact: vec![true, true, true].into(),
        };
        assert_eq!(
            round_trip(&contacts, encode_contacts, decode_contacts).0,
            contacts
        );
        let battery = Battery {
            step: 30,
            time_s: 1.0,
            soc: vec![0.9; 4].into(),
            voltage_v: vec![4.0; 4].into(),
            current_a: vec![0.1, -0.2, 0.0, 0.3].into(),
            charger: vec![
                ChargerState::Unplugged,
                ChargerState::Charging,
                ChargerState::Charged,
                ChargerState::Fault,
            ]
            .into(),
            cut_off: vec![false, false, false, true].into(),
            reported: vec![false, true, false, false].into(),
            events: vec![PowerEventInfo {
                robot: 3,
                text: "cut off".into(),
                voltage_v: 3.2,
            }]
            .into(),
        };
        assert_eq!(
            round_trip(&battery, encode_battery, decode_battery).0,
            battery
        );
        let checks = StepChecks {
            step: 1,
            time_s: 0.0,
            outside_boundaries: true,
            too_close: false,
            actuator_limit: true,
            min_pair_distance_m: None,
        };
        assert_eq!(round_trip(&checks, encode_checks, decode_checks).0, checks);
    }

    #[test]
    fn raw_commands_equal_to_nominal_are_left_out_and_put_back() {
        let mut m = Commands {
            step: 2,
            time_s: 0.066,
            raw_kind: "unicycle".into(),
            raw: vec![[0.1, f64::NAN]].into(),
            nominal: vec![[0.1, f64::NAN]].into(),
            safe: vec![[0.1, 0.0]].into(),
            applied: vec![[0.1, 0.0]].into(),
            actuator_exceeded: vec![false].into(),
        };
        let (back, same) = round_trip(&m, encode_commands, decode_commands);
        assert_eq!(back.raw[0][0], 0.1);
        assert!(back.raw[0][1].is_nan());
        m.raw = vec![[0.2, 0.0]].into();
        let (back, differ) = round_trip(&m, encode_commands, decode_commands);
        assert_eq!(back.raw.as_ref(), [[0.2, 0.0]]);
        // one packed field of two doubles more: tag, length, 16 bytes
        assert_eq!(differ.len(), same.len() + 18);
    }

    #[test]
    fn malformed_messages_are_errors_that_say_so() {
        let mut buf = Vec::new();
        encode_state(
            &mut buf,
            &RobotState {
                step: 1,
                time_s: 0.5,
                velocities: vec![[1.0, 2.0, 3.0]].into(),
                lost: vec![false].into(),
            },
        );
        // into the last velocity (`lost` is the last 3 bytes)
        let cut = decode_state(&buf[..buf.len() - 5]).unwrap_err();
        assert!(!cut.0.is_empty());
        // 4 doubles are not [vx, vy, omega] triples
        let mut odd = Vec::new();
        put(
            &mut odd,
            &pb::RobotState {
                step: 1,
                time_s: 0.5,
                velocities: vec![0.0; 4],
                lost: vec![],
            },
        );
        let e = decode_state(&odd).unwrap_err();
        assert!(e.0.contains("`velocities` has 4 entries"), "{e}");
        // a body kind step.proto does not have
        let mut unknown = Vec::new();
        put(
            &mut unknown,
            &pb::Contacts {
                step: 0,
                time_s: 0.0,
                contacts: vec![pb::Contact {
                    a_kind: 9,
                    ..Default::default()
                }],
                in_contact: vec![],
            },
        );
        let e = decode_contacts(&unknown).unwrap_err();
        assert_eq!(e.0, "unknown body kind 9");
    }
}
