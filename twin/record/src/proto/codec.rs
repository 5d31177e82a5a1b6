//! The per-step messages to and from their protobuf types (generated from
//! `proto/` at build time by `build.rs`). Each message's fields are listed
//! once, in a `message!` below, and that names all the fields of both
//! types (struct patterns and literals without `..`): a field added to the
//! `.proto` or to a [`crate::schema`] type and not carried across does not
//! compile.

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

/// A value of the schema types and its form in the generated types.
pub trait OnWire: Sized {
    type Wire;
    fn to_wire(&self) -> Self::Wire;
    /// The value, or what is wrong with the wire form.
    fn from_wire(w: Self::Wire) -> Result<Self, String>;
}

/// Encodes `m`, appending it to `buf`.
pub fn encode<M: OnWire<Wire: Message>>(buf: &mut Vec<u8>, m: &M) {
    m.to_wire()
        .encode(buf)
        .expect("a Vec<u8> has room for any message");
}

/// Decodes a message of type `M` from `buf`.
pub fn decode<M: OnWire<Wire: Message + Default>>(buf: &[u8]) -> Result<M, WireError> {
    let w = M::Wire::decode(buf).map_err(|e| WireError(e.to_string()))?;
    M::from_wire(w).map_err(WireError)
}

/// The same on the wire.
macro_rules! as_is {
    ($($t:ty),+) => {$(
        impl OnWire for $t {
            type Wire = $t;
            fn to_wire(&self) -> $t {
                self.clone()
            }
            fn from_wire(w: $t) -> Result<Self, String> {
                Ok(w)
            }
        }
    )+};
}
as_is!(u64, u32, f64, bool, String);

impl OnWire for Cow<'_, str> {
    type Wire = String;
    fn to_wire(&self) -> String {
        self.to_string()
    }
    fn from_wire(w: String) -> Result<Self, String> {
        Ok(Cow::Owned(w))
    }
}

/// Per-robot arrays: element by element.
macro_rules! arrays {
    ($($t:ty),+) => {$(
        impl OnWire for Cow<'_, [$t]> {
            type Wire = Vec<<$t as OnWire>::Wire>;
            fn to_wire(&self) -> Self::Wire {
                self.iter().map(OnWire::to_wire).collect()
            }
            fn from_wire(w: Self::Wire) -> Result<Self, String> {
                w.into_iter()
                    .map(<$t>::from_wire)
                    .collect::<Result<Vec<_>, _>>()
                    .map(Cow::Owned)
            }
        }
    )+};
}
arrays!(
    f64,
    bool,
    ChargerState,
    ActiveConstraint,
    Contact,
    PowerEventInfo,
    Pose
);

/// Pairs and triples (`[v, omega]`, `[vx, vy, omega]`): flattened.
impl<const N: usize> OnWire for Cow<'_, [[f64; N]]> {
    type Wire = Vec<f64>;
    fn to_wire(&self) -> Vec<f64> {
        self.as_flattened().to_vec()
    }
    fn from_wire(flat: Vec<f64>) -> Result<Self, String> {
        if !flat.len().is_multiple_of(N) {
            return Err(format!("{} entries, not a multiple of {N}", flat.len()));
        }
        Ok(Cow::Owned(
            flat.chunks_exact(N)
                .map(|c| std::array::from_fn(|i| c[i]))
                .collect(),
        ))
    }
}

/// `min_pair_distance_m`: NaN for none (fewer than two robots).
impl OnWire for Option<f64> {
    type Wire = f64;
    fn to_wire(&self) -> f64 {
        self.unwrap_or(f64::NAN)
    }
    fn from_wire(w: f64) -> Result<Self, String> {
        Ok(Some(w).filter(|d| !d.is_nan()))
    }
}

/// `ActiveConstraint.j`: -1 for none (speed, drive).
impl OnWire for Option<u32> {
    type Wire = i32;
    fn to_wire(&self) -> i32 {
        self.map_or(-1, |j| i32::try_from(j).unwrap_or(i32::MAX))
    }
    fn from_wire(w: i32) -> Result<Self, String> {
        Ok(u32::try_from(w).ok())
    }
}

impl OnWire for ChargerState {
    type Wire = i32;
    fn to_wire(&self) -> i32 {
        match self {
            ChargerState::Unplugged => pb::ChargerState::Unplugged,
            ChargerState::Charging => pb::ChargerState::Charging,
            ChargerState::Charged => pb::ChargerState::Charged,
            ChargerState::Fault => pb::ChargerState::Fault,
        }
        .into()
    }
    fn from_wire(w: i32) -> Result<Self, String> {
        Ok(
            match pb::ChargerState::try_from(w).map_err(|_| format!("unknown charger state {w}"))? {
                pb::ChargerState::Unplugged => ChargerState::Unplugged,
                pb::ChargerState::Charging => ChargerState::Charging,
                pb::ChargerState::Charged => ChargerState::Charged,
                pb::ChargerState::Fault => ChargerState::Fault,
            },
        )
    }
}

/// A message whose fields have the same names in both types, each
/// converted by its [`OnWire`]; `with (to, from)`: `to(&ours, &mut wire)`
/// after the fields are converted, `from(&mut wire)` before.
macro_rules! message {
    ($ours:ident $(<$lt:lifetime>)?, $theirs:path { $($f:ident),+ $(,)? }
     $(with ($to:path, $from:path))?) => {
        impl OnWire for $ours$(<$lt>)? {
            type Wire = $theirs;
            fn to_wire(&self) -> $theirs {
                type W = $theirs;
                let $ours { $($f),+ } = self;
                #[allow(unused_mut)]
                let mut w = W { $($f: OnWire::to_wire($f)),+ };
                $($to(self, &mut w);)?
                w
            }
            fn from_wire(#[allow(unused_mut)] mut w: $theirs) -> Result<Self, String> {
                type W = $theirs;
                $($from(&mut w);)?
                let W { $($f),+ } = w;
                Ok($ours {
                    $($f: OnWire::from_wire($f)
                        .map_err(|e| format!("`{}`: {e}", stringify!($f)))?),+
                })
            }
        }
    };
}

message!(
    PosesInFrame<'_>,
    fpb::PosesInFrame {
        timestamp,
        frame_id,
        poses
    }
);
message!(
    Pose,
    fpb::Pose {
        position,
        orientation
    }
);
message!(
    RobotState<'_>,
    pb::RobotState {
        step,
        time_s,
        velocities,
        lost
    }
);
message!(
    Commands<'_>,
    pb::Commands {
        step,
        time_s,
        raw_kind,
        raw,
        nominal,
        safe,
        applied,
        actuator_exceeded,
    } with (omit_raw, restore_raw)
);
message!(ActiveConstraint, pb::ActiveConstraint { kind, i, j });
message!(
    Barrier<'_>,
    pb::Barrier {
        step,
        time_s,
        status,
        modified,
        braked,
        deviation_mps,
        active,
    }
);
message!(
    Contacts<'_>,
    pb::Contacts {
        step,
        time_s,
        contacts,
        in_contact
    }
);
message!(
    Damage<'_>,
    pb::Damage {
        step,
        time_s,
        increment_j,
        damage_j,
        safety_score,
        total_damage_j,
        experiment_safety_score,
    }
);
message!(
    StepChecks,
    pb::StepChecks {
        step,
        time_s,
        outside_boundaries,
        too_close,
        actuator_limit,
        min_pair_distance_m,
    }
);
message!(
    PowerEventInfo,
    pb::PowerEvent {
        robot,
        text,
        voltage_v
    }
);
message!(
    Battery<'_>,
    pb::Battery {
        step,
        time_s,
        soc,
        voltage_v,
        current_a,
        charger,
        cut_off,
        reported,
        events,
    }
);
message!(
    StageTimes,
    pb::StageTimes {
        step,
        time_s,
        sense_s,
        control_s,
        safety_s,
        actuate_s,
        physics_s,
        score_s,
        total_s,
    }
);

/// `foxglove.Time` as `google.protobuf.Timestamp` (always written).
impl OnWire for Time {
    type Wire = Option<prost_types::Timestamp>;
    fn to_wire(&self) -> Self::Wire {
        let Time { sec, nsec } = *self;
        Some(prost_types::Timestamp {
            seconds: i64::from(sec),
            // below 1e9
            nanos: nsec as i32,
        })
    }
    fn from_wire(w: Self::Wire) -> Result<Self, String> {
        let prost_types::Timestamp { seconds, nanos } = w.unwrap_or_default();
        Ok(Time {
            sec: u32::try_from(seconds).map_err(|_| format!("seconds {seconds} out of range"))?,
            nsec: u32::try_from(nanos).map_err(|_| format!("nanos {nanos} out of range"))?,
        })
    }
}

impl OnWire for Vector3 {
    type Wire = Option<fpb::Vector3>;
    fn to_wire(&self) -> Self::Wire {
        let Vector3 { x, y, z } = *self;
        Some(fpb::Vector3 { x, y, z })
    }
    fn from_wire(w: Self::Wire) -> Result<Self, String> {
        let fpb::Vector3 { x, y, z } = w.unwrap_or_default();
        Ok(Vector3 { x, y, z })
    }
}

impl OnWire for Quaternion {
    type Wire = Option<fpb::Quaternion>;
    fn to_wire(&self) -> Self::Wire {
        let Quaternion { x, y, z, w } = *self;
        Some(fpb::Quaternion { x, y, z, w })
    }
    fn from_wire(q: Self::Wire) -> Result<Self, String> {
        let fpb::Quaternion { x, y, z, w } = q.unwrap_or_default();
        Ok(Quaternion { x, y, z, w })
    }
}

/// `(kind, index)` of a body on the wire.
fn body_fields(b: Body) -> (i32, u32) {
    let (kind, index) = match b {
        Body::Robot(i) => (pb::BodyKind::Robot, i),
        Body::Wall => (pb::BodyKind::Wall, 0),
        Body::Obstacle(k) => (pb::BodyKind::Obstacle, k),
    };
    (kind.into(), index)
}

fn body_of(kind: i32, index: u32) -> Result<Body, String> {
    Ok(
        match pb::BodyKind::try_from(kind).map_err(|_| format!("unknown body kind {kind}"))? {
            pb::BodyKind::Robot => Body::Robot(index),
            pb::BodyKind::Wall => Body::Wall,
            pb::BodyKind::Obstacle => Body::Obstacle(index),
        },
    )
}

/// A contact: its bodies and vectors are flat fields on the wire.
impl OnWire for Contact {
    type Wire = pb::Contact;
    fn to_wire(&self) -> pb::Contact {
        let Contact {
            a,
            b,
            point_m: [point_x_m, point_y_m],
            normal: [normal_x, normal_y],
            impulse_ns,
        } = *self;
        let ((a_kind, a_index), (b_kind, b_index)) = (body_fields(a), body_fields(b));
        pb::Contact {
            a_kind,
            a_index,
            b_kind,
            b_index,
            point_x_m,
            point_y_m,
            normal_x,
            normal_y,
            impulse_ns,
        }
    }
    fn from_wire(w: pb::Contact) -> Result<Self, String> {
        let pb::Contact {
            a_kind,
            a_index,
            b_kind,
            b_index,
            point_x_m,
            point_y_m,
            normal_x,
            normal_y,
            impulse_ns,
        } = w;
        Ok(Contact {
            a: body_of(a_kind, a_index)?,
            b: body_of(b_kind, b_index)?,
            point_m: [point_x_m, point_y_m],
            normal: [normal_x, normal_y],
            impulse_ns,
        })
    }
}

/// Whether `a` and `b` hold the same bits (NaN included).
fn same_bits(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits())
}

/// `twin.Commands`: `raw` is left out when it is `nominal` bit for bit
/// (unicycle controllers).
fn omit_raw(m: &Commands<'_>, w: &mut pb::Commands) {
    if same_bits(&m.raw, &m.nominal) {
        w.raw.clear();
    }
}

/// `twin.Commands`: an absent `raw` is `nominal`.
fn restore_raw(w: &mut pb::Commands) {
    if w.raw.is_empty() {
        w.raw.clone_from(&w.nominal);
    }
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
        assert_eq!(round_trip(&barrier, encode, decode).0, barrier);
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
        assert_eq!(round_trip(&contacts, encode, decode).0, contacts);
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
        assert_eq!(round_trip(&battery, encode, decode).0, battery);
        let checks = StepChecks {
            step: 1,
            time_s: 0.0,
            outside_boundaries: true,
            too_close: false,
            actuator_limit: true,
            min_pair_distance_m: None,
        };
        assert_eq!(round_trip(&checks, encode, decode).0, checks);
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
        let (back, same) = round_trip(&m, encode, decode);
        assert_eq!(back.raw[0][0], 0.1);
        assert!(back.raw[0][1].is_nan());
        m.raw = vec![[0.2, 0.0]].into();
        let (back, differ) = round_trip(&m, encode, decode);
        assert_eq!(back.raw.as_ref(), [[0.2, 0.0]]);
        // one packed field of two doubles more: tag, length, 16 bytes
        assert_eq!(differ.len(), same.len() + 18);
    }

    #[test]
    fn malformed_messages_are_errors_that_say_so() {
        let mut buf = Vec::new();
        encode(
            &mut buf,
            &RobotState {
                step: 1,
                time_s: 0.5,
                velocities: vec![[1.0, 2.0, 3.0]].into(),
                lost: vec![false].into(),
            },
        );
        // into the last velocity (`lost` is the last 3 bytes)
        let cut = decode::<RobotState>(&buf[..buf.len() - 5]).unwrap_err();
        assert!(!cut.0.is_empty());
        // 4 doubles are not [vx, vy, omega] triples
        let mut odd = Vec::new();
        pb::RobotState {
            step: 1,
            time_s: 0.5,
            velocities: vec![0.0; 4],
            lost: vec![],
        }
        .encode(&mut odd)
        .unwrap();
        let e = decode::<RobotState>(&odd).unwrap_err();
        assert_eq!(e.0, "`velocities`: 4 entries, not a multiple of 3");
        // a body kind step.proto does not have
        let mut unknown = Vec::new();
        pb::Contacts {
            step: 0,
            time_s: 0.0,
            contacts: vec![pb::Contact {
                a_kind: 9,
                ..Default::default()
            }],
            in_contact: vec![],
        }
        .encode(&mut unknown)
        .unwrap();
        let e = decode::<Contacts>(&unknown).unwrap_err();
        assert_eq!(e.0, "`contacts`: unknown body kind 9");
    }
}
