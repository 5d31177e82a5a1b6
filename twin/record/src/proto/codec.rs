//! Encoding and decoding the per-step messages (see `proto/twin/step.proto`
//! and Foxglove's `PosesInFrame.proto`).

use std::borrow::Cow;

use super::wire::{Decoder, Encoder, Value, WireError, double_len, uint_len};
use crate::schema::{
    ActiveConstraint, Barrier, Battery, Body, ChargerState, Commands, Contact, Contacts, Damage,
    Pose, PosesInFrame, PowerEventInfo, Quaternion, RobotState, StageTimes, StepChecks, Time,
    Vector3,
};

fn bad(what: String) -> WireError {
    WireError(what)
}

/// Calls `f` with every field of `buf`.
fn fields<'a>(
    buf: &'a [u8],
    mut f: impl FnMut(u32, Value<'a>) -> Result<(), WireError>,
) -> Result<(), WireError> {
    let mut d = Decoder::new(buf);
    while let Some((n, v)) = d.next_field()? {
        f(n, v)?;
    }
    Ok(())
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

fn u32_of(v: Value<'_>) -> Result<u32, WireError> {
    u32::try_from(v.uint()?).map_err(|_| bad("a uint32 is out of range".into()))
}

pub fn encode_poses(e: &mut Encoder, m: &PosesInFrame<'_>) {
    e.message(1, |t| {
        t.int(1, i64::from(m.timestamp.sec));
        t.int(2, i64::from(m.timestamp.nsec));
    });
    e.bytes(2, m.frame_id.as_bytes());
    for p in m.poses.iter() {
        let (v, q) = (p.position, p.orientation);
        let planar = v.z.to_bits() == 0 && q.x.to_bits() == 0 && q.y.to_bits() == 0;
        let full = [v.x, v.y, q.z, q.w].iter().all(|x| x.to_bits() != 0);
        if planar && full {
            // The usual pose: x, y and a rotation about z, all non-zero:
            // pose { position { x y } orientation { z w } }, 42 bytes.
            let mut b = [0u8; 42];
            b[..4].copy_from_slice(&[0x1a, 40, 0x0a, 18]);
            b[4] = 0x09;
            b[5..13].copy_from_slice(&v.x.to_le_bytes());
            b[13] = 0x11;
            b[14..22].copy_from_slice(&v.y.to_le_bytes());
            b[22..24].copy_from_slice(&[0x12, 18]);
            b[24] = 0x19;
            b[25..33].copy_from_slice(&q.z.to_le_bytes());
            b[33] = 0x21;
            b[34..42].copy_from_slice(&q.w.to_le_bytes());
            e.buf.extend_from_slice(&b);
            continue;
        }
        let pos_len = double_len(v.x) + double_len(v.y) + double_len(v.z);
        let ori_len = double_len(q.x) + double_len(q.y) + double_len(q.z) + double_len(q.w);
        e.short_message(3, 4 + pos_len + ori_len, |pe| {
            pe.short_message(1, pos_len, |e| {
                e.double(1, v.x);
                e.double(2, v.y);
                e.double(3, v.z);
            });
            pe.short_message(2, ori_len, |e| {
                e.double(1, q.x);
                e.double(2, q.y);
                e.double(3, q.z);
                e.double(4, q.w);
            });
        });
    }
}

pub fn decode_poses(buf: &[u8]) -> Result<PosesInFrame<'static>, WireError> {
    let mut timestamp = Time::default();
    let mut frame_id = String::new();
    let mut poses = Vec::new();
    fields(buf, |n, v| {
        match n {
            1 => fields(v.bytes()?, |n, v| {
                match n {
                    1 => {
                        timestamp.sec = u32::try_from(v.uint()?)
                            .map_err(|_| bad("seconds out of range".into()))?
                    }
                    2 => timestamp.nsec = u32_of(v)?,
                    _ => {}
                }
                Ok(())
            })?,
            2 => frame_id = v.string()?,
            3 => {
                let mut p = Pose {
                    position: Vector3::default(),
                    orientation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: 0.0,
                    },
                };
                fields(v.bytes()?, |n, v| {
                    match n {
                        1 => fields(v.bytes()?, |n, v| {
                            match n {
                                1 => p.position.x = v.double()?,
                                2 => p.position.y = v.double()?,
                                3 => p.position.z = v.double()?,
                                _ => {}
                            }
                            Ok(())
                        })?,
                        2 => fields(v.bytes()?, |n, v| {
                            let q = &mut p.orientation;
                            match n {
                                1 => q.x = v.double()?,
                                2 => q.y = v.double()?,
                                3 => q.z = v.double()?,
                                4 => q.w = v.double()?,
                                _ => {}
                            }
                            Ok(())
                        })?,
                        _ => {}
                    }
                    Ok(())
                })?;
                poses.push(p);
            }
            _ => {}
        }
        Ok(())
    })?;
    Ok(PosesInFrame {
        timestamp,
        frame_id: Cow::Owned(frame_id),
        poses: Cow::Owned(poses),
    })
}

pub fn encode_state(e: &mut Encoder, m: &RobotState<'_>) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    e.doubles(3, m.velocities.as_flattened());
    e.bools(4, &m.lost);
}

pub fn decode_state(buf: &[u8]) -> Result<RobotState<'static>, WireError> {
    let (mut step, mut time_s, mut vel, mut lost) = (0, 0.0, Vec::new(), Vec::new());
    fields(buf, |n, v| {
        match n {
            1 => step = v.uint()?,
            2 => time_s = v.double()?,
            3 => v.doubles_into(&mut vel)?,
            4 => v.bools_into(&mut lost)?,
            _ => {}
        }
        Ok(())
    })?;
    Ok(RobotState {
        step,
        time_s,
        velocities: groups("velocities", &vel)?,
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

pub fn encode_commands(e: &mut Encoder, m: &Commands<'_>) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    e.bytes(3, m.raw_kind.as_bytes());
    // `raw` is left out when it is `nominal` bit for bit (unicycle
    // controllers): the reader puts it back.
    if !same_bits(&m.raw, &m.nominal) {
        e.doubles(4, m.raw.as_flattened());
    }
    e.doubles(5, m.nominal.as_flattened());
    e.doubles(6, m.safe.as_flattened());
    e.doubles(7, m.applied.as_flattened());
    e.bools(8, &m.actuator_exceeded);
}

pub fn decode_commands(buf: &[u8]) -> Result<Commands<'static>, WireError> {
    let (mut step, mut time_s, mut kind) = (0, 0.0, String::new());
    let mut arrays: [Vec<f64>; 4] = Default::default();
    let mut exceeded = Vec::new();
    fields(buf, |n, v| {
        match n {
            1 => step = v.uint()?,
            2 => time_s = v.double()?,
            3 => kind = v.string()?,
            4..=7 => v.doubles_into(&mut arrays[n as usize - 4])?,
            8 => v.bools_into(&mut exceeded)?,
            _ => {}
        }
        Ok(())
    })?;
    if arrays[0].is_empty() {
        arrays[0] = arrays[1].clone();
    }
    Ok(Commands {
        step,
        time_s,
        raw_kind: Cow::Owned(kind),
        raw: groups("raw", &arrays[0])?,
        nominal: groups("nominal", &arrays[1])?,
        safe: groups("safe", &arrays[2])?,
        applied: groups("applied", &arrays[3])?,
        actuator_exceeded: Cow::Owned(exceeded),
    })
}

pub fn encode_barrier(e: &mut Encoder, m: &Barrier<'_>) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    e.bytes(3, m.status.as_bytes());
    e.bools(4, &m.modified);
    e.bools(5, &m.braked);
    e.doubles(6, &m.deviation_mps);
    for a in m.active.iter() {
        e.message(7, |c| {
            c.bytes(1, a.kind.as_bytes());
            c.uint(2, u64::from(a.i));
            c.int(3, a.j.map_or(-1, i64::from));
        });
    }
}

pub fn decode_barrier(buf: &[u8]) -> Result<Barrier<'static>, WireError> {
    let (mut step, mut time_s, mut status) = (0, 0.0, String::new());
    let (mut modified, mut braked, mut dev, mut active) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    fields(buf, |n, v| {
        match n {
            1 => step = v.uint()?,
            2 => time_s = v.double()?,
            3 => status = v.string()?,
            4 => v.bools_into(&mut modified)?,
            5 => v.bools_into(&mut braked)?,
            6 => v.doubles_into(&mut dev)?,
            7 => {
                let mut a = ActiveConstraint {
                    kind: String::new(),
                    i: 0,
                    j: Some(0),
                };
                fields(v.bytes()?, |n, v| {
                    match n {
                        1 => a.kind = v.string()?,
                        2 => a.i = u32_of(v)?,
                        3 => a.j = u32::try_from(v.uint()? as i64).ok(),
                        _ => {}
                    }
                    Ok(())
                })?;
                active.push(a);
            }
            _ => {}
        }
        Ok(())
    })?;
    Ok(Barrier {
        step,
        time_s,
        status: Cow::Owned(status),
        modified: Cow::Owned(modified),
        braked: Cow::Owned(braked),
        deviation_mps: Cow::Owned(dev),
        active: Cow::Owned(active),
    })
}

/// `(kind, index)` of a body on the wire (`twin.BodyKind`, index).
fn body_fields(b: Body) -> (u64, u64) {
    match b {
        Body::Robot(i) => (0, u64::from(i)),
        Body::Wall => (1, 0),
        Body::Obstacle(k) => (2, u64::from(k)),
    }
}

fn body_of(kind: u64, index: u32) -> Result<Body, WireError> {
    match kind {
        0 => Ok(Body::Robot(index)),
        1 => Ok(Body::Wall),
        2 => Ok(Body::Obstacle(index)),
        k => Err(bad(format!("unknown body kind {k}"))),
    }
}

pub fn encode_contacts(e: &mut Encoder, m: &Contacts<'_>) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    for c in m.contacts.iter() {
        let ((ak, ai), (bk, bi)) = (body_fields(c.a), body_fields(c.b));
        let doubles = [
            c.point_m[0],
            c.point_m[1],
            c.normal[0],
            c.normal[1],
            c.impulse_ns,
        ];
        let len = [ak, ai, bk, bi].into_iter().map(uint_len).sum::<usize>()
            + doubles.into_iter().map(double_len).sum::<usize>();
        e.short_message(3, len, |ce| {
            ce.uint(1, ak);
            ce.uint(2, ai);
            ce.uint(3, bk);
            ce.uint(4, bi);
            for (f, x) in (5..).zip(doubles) {
                ce.double(f, x);
            }
        });
    }
    e.bools(4, &m.in_contact);
}

pub fn decode_contacts(buf: &[u8]) -> Result<Contacts<'static>, WireError> {
    let (mut step, mut time_s, mut contacts, mut in_contact) = (0, 0.0, Vec::new(), Vec::new());
    fields(buf, |n, v| {
        match n {
            1 => step = v.uint()?,
            2 => time_s = v.double()?,
            3 => {
                let (mut kinds, mut index) = ([0u64; 2], [0u32; 2]);
                let mut d = [0.0f64; 5];
                fields(v.bytes()?, |n, v| {
                    match n {
                        1 | 3 => kinds[(n / 3) as usize] = v.uint()?,
                        2 | 4 => index[(n / 4) as usize] = u32_of(v)?,
                        5..=9 => d[n as usize - 5] = v.double()?,
                        _ => {}
                    }
                    Ok(())
                })?;
                contacts.push(Contact {
                    a: body_of(kinds[0], index[0])?,
                    b: body_of(kinds[1], index[1])?,
                    point_m: [d[0], d[1]],
                    normal: [d[2], d[3]],
                    impulse_ns: d[4],
                });
            }
            4 => v.bools_into(&mut in_contact)?,
            _ => {}
        }
        Ok(())
    })?;
    Ok(Contacts {
        step,
        time_s,
        contacts: Cow::Owned(contacts),
        in_contact: Cow::Owned(in_contact),
    })
}

pub fn encode_damage(e: &mut Encoder, m: &Damage<'_>) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    e.doubles(3, &m.increment_j);
    e.doubles(4, &m.damage_j);
    e.doubles(5, &m.safety_score);
    e.double(6, m.total_damage_j);
    e.double(7, m.experiment_safety_score);
}

pub fn decode_damage(buf: &[u8]) -> Result<Damage<'static>, WireError> {
    let (mut step, mut time_s) = (0, 0.0);
    let mut arrays: [Vec<f64>; 3] = Default::default();
    let (mut total, mut score) = (0.0, 0.0);
    fields(buf, |n, v| {
        match n {
            1 => step = v.uint()?,
            2 => time_s = v.double()?,
            3..=5 => v.doubles_into(&mut arrays[n as usize - 3])?,
            6 => total = v.double()?,
            7 => score = v.double()?,
            _ => {}
        }
        Ok(())
    })?;
    let [increment_j, damage_j, safety_score] = arrays;
    Ok(Damage {
        step,
        time_s,
        increment_j: Cow::Owned(increment_j),
        damage_j: Cow::Owned(damage_j),
        safety_score: Cow::Owned(safety_score),
        total_damage_j: total,
        experiment_safety_score: score,
    })
}

pub fn encode_checks(e: &mut Encoder, m: &StepChecks) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    e.uint(3, u64::from(m.outside_boundaries));
    e.uint(4, u64::from(m.too_close));
    e.uint(5, u64::from(m.actuator_limit));
    e.double(6, m.min_pair_distance_m.unwrap_or(f64::NAN));
}

pub fn decode_checks(buf: &[u8]) -> Result<StepChecks, WireError> {
    let mut c = StepChecks {
        step: 0,
        time_s: 0.0,
        outside_boundaries: false,
        too_close: false,
        actuator_limit: false,
        min_pair_distance_m: Some(0.0),
    };
    fields(buf, |n, v| {
        match n {
            1 => c.step = v.uint()?,
            2 => c.time_s = v.double()?,
            3 => c.outside_boundaries = v.uint()? != 0,
            4 => c.too_close = v.uint()? != 0,
            5 => c.actuator_limit = v.uint()? != 0,
            6 => c.min_pair_distance_m = Some(v.double()?).filter(|d| !d.is_nan()),
            _ => {}
        }
        Ok(())
    })?;
    Ok(c)
}

pub fn encode_stage_times(e: &mut Encoder, m: &StageTimes) {
    e.uint(1, m.step);
    for (i, x) in [
        m.time_s,
        m.sense_s,
        m.control_s,
        m.safety_s,
        m.actuate_s,
        m.physics_s,
        m.score_s,
        m.total_s,
    ]
    .into_iter()
    .enumerate()
    {
        e.double(i as u32 + 2, x);
    }
}

pub fn decode_stage_times(buf: &[u8]) -> Result<StageTimes, WireError> {
    let mut t = StageTimes::default();
    fields(buf, |n, v| {
        match n {
            1 => t.step = v.uint()?,
            2..=9 => {
                let x = v.double()?;
                *[
                    &mut t.time_s,
                    &mut t.sense_s,
                    &mut t.control_s,
                    &mut t.safety_s,
                    &mut t.actuate_s,
                    &mut t.physics_s,
                    &mut t.score_s,
                    &mut t.total_s,
                ][n as usize - 2] = x;
            }
            _ => {}
        }
        Ok(())
    })?;
    Ok(t)
}

fn charger_code(c: ChargerState) -> u8 {
    match c {
        ChargerState::Unplugged => 0,
        ChargerState::Charging => 1,
        ChargerState::Charged => 2,
        ChargerState::Fault => 3,
    }
}

fn charger_of(code: u64) -> Result<ChargerState, WireError> {
    Ok(match code {
        0 => ChargerState::Unplugged,
        1 => ChargerState::Charging,
        2 => ChargerState::Charged,
        3 => ChargerState::Fault,
        k => return Err(bad(format!("unknown charger state {k}"))),
    })
}

pub fn encode_battery(e: &mut Encoder, m: &Battery<'_>) {
    e.uint(1, m.step);
    e.double(2, m.time_s);
    e.doubles(3, &m.soc);
    e.doubles(4, &m.voltage_v);
    e.doubles(5, &m.current_a);
    e.small_uints(6, m.charger.iter().map(|c| charger_code(*c)));
    e.bools(7, &m.cut_off);
    e.bools(8, &m.reported);
    for ev in m.events.iter() {
        e.message(9, |p| {
            p.uint(1, u64::from(ev.robot));
            p.bytes(2, ev.text.as_bytes());
            p.double(3, ev.voltage_v);
        });
    }
}

pub fn decode_battery(buf: &[u8]) -> Result<Battery<'static>, WireError> {
    let (mut step, mut time_s) = (0, 0.0);
    let mut arrays: [Vec<f64>; 3] = Default::default();
    let (mut codes, mut cut_off, mut reported, mut events) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    fields(buf, |n, v| {
        match n {
            1 => step = v.uint()?,
            2 => time_s = v.double()?,
            3..=5 => v.doubles_into(&mut arrays[n as usize - 3])?,
            6 => v.uints_into(&mut codes)?,
            7 => v.bools_into(&mut cut_off)?,
            8 => v.bools_into(&mut reported)?,
            9 => {
                let mut ev = PowerEventInfo {
                    robot: 0,
                    text: String::new(),
                    voltage_v: 0.0,
                };
                fields(v.bytes()?, |n, v| {
                    match n {
                        1 => ev.robot = u32_of(v)?,
                        2 => ev.text = v.string()?,
                        3 => ev.voltage_v = v.double()?,
                        _ => {}
                    }
                    Ok(())
                })?;
                events.push(ev);
            }
            _ => {}
        }
        Ok(())
    })?;
    let charger = codes
        .into_iter()
        .map(charger_of)
        .collect::<Result<Vec<_>, _>>()?;
    let [soc, voltage_v, current_a] = arrays;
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
