//! The protobuf schemas of the per-step channels: Foxglove's
//! `foxglove.PosesInFrame` (as Foxglove publishes it) and the twin's own
//! (`twin/record/proto/twin/step.proto`). Field numbers are the wire format:
//! never reuse or renumber them.

use super::descriptor::Ty::{self, Bool, Double, Int32, Int64, Uint32, Uint64};
use super::descriptor::{Enum, File, Message, descriptor_set, field as f, repeated as r};

const TIMESTAMP: File = File {
    name: "google/protobuf/timestamp.proto",
    package: "google.protobuf",
    dependencies: &[],
    enums: &[],
    messages: &[Message {
        name: "Timestamp",
        fields: &[f("seconds", 1, Int64), f("nanos", 2, Int32)],
        enums: &[],
    }],
};

const VECTOR3: File = File {
    name: "foxglove/Vector3.proto",
    package: "foxglove",
    dependencies: &[],
    enums: &[],
    messages: &[Message {
        name: "Vector3",
        fields: &[f("x", 1, Double), f("y", 2, Double), f("z", 3, Double)],
        enums: &[],
    }],
};

const QUATERNION: File = File {
    name: "foxglove/Quaternion.proto",
    package: "foxglove",
    dependencies: &[],
    enums: &[],
    messages: &[Message {
        name: "Quaternion",
        fields: &[
            f("x", 1, Double),
            f("y", 2, Double),
            f("z", 3, Double),
            f("w", 4, Double),
        ],
        enums: &[],
    }],
};

const POSE: File = File {
    name: "foxglove/Pose.proto",
    package: "foxglove",
    dependencies: &["foxglove/Quaternion.proto", "foxglove/Vector3.proto"],
    enums: &[],
    messages: &[Message {
        name: "Pose",
        fields: &[
            f("position", 1, Ty::Message(".foxglove.Vector3")),
            f("orientation", 2, Ty::Message(".foxglove.Quaternion")),
        ],
        enums: &[],
    }],
};

const POSES_IN_FRAME: File = File {
    name: "foxglove/PosesInFrame.proto",
    package: "foxglove",
    dependencies: &["foxglove/Pose.proto", "google/protobuf/timestamp.proto"],
    enums: &[],
    messages: &[Message {
        name: "PosesInFrame",
        fields: &[
            f("timestamp", 1, Ty::Message(".google.protobuf.Timestamp")),
            f("frame_id", 2, Ty::String),
            r("poses", 3, Ty::Message(".foxglove.Pose")),
        ],
        enums: &[],
    }],
};

/// `twin/step.proto`: the twin's per-step messages.
pub const TWIN_STEP: File = File {
    name: "twin/step.proto",
    package: "twin",
    dependencies: &[],
    enums: &[
        Enum {
            name: "BodyKind",
            values: &[("ROBOT", 0), ("WALL", 1), ("OBSTACLE", 2)],
        },
        Enum {
            name: "ChargerState",
            values: &[
                ("UNPLUGGED", 0),
                ("CHARGING", 1),
                ("CHARGED", 2),
                ("FAULT", 3),
            ],
        },
    ],
    messages: &[
        Message {
            name: "RobotState",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                r("velocities", 3, Double),
                r("lost", 4, Bool),
            ],
            enums: &[],
        },
        Message {
            name: "Commands",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                f("raw_kind", 3, Ty::String),
                r("raw", 4, Double),
                r("nominal", 5, Double),
                r("safe", 6, Double),
                r("applied", 7, Double),
                r("actuator_exceeded", 8, Bool),
            ],
            enums: &[],
        },
        Message {
            name: "ActiveConstraint",
            fields: &[
                f("kind", 1, Ty::String),
                f("i", 2, Uint32),
                f("j", 3, Int32),
            ],
            enums: &[],
        },
        Message {
            name: "Barrier",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                f("status", 3, Ty::String),
                r("modified", 4, Bool),
                r("braked", 5, Bool),
                r("deviation_mps", 6, Double),
                r("active", 7, Ty::Message(".twin.ActiveConstraint")),
            ],
            enums: &[],
        },
        Message {
            name: "Contact",
            fields: &[
                f("a_kind", 1, Ty::Enum(".twin.BodyKind")),
                f("a_index", 2, Uint32),
                f("b_kind", 3, Ty::Enum(".twin.BodyKind")),
                f("b_index", 4, Uint32),
                f("point_x_m", 5, Double),
                f("point_y_m", 6, Double),
                f("normal_x", 7, Double),
                f("normal_y", 8, Double),
                f("impulse_ns", 9, Double),
            ],
            enums: &[],
        },
        Message {
            name: "Contacts",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                r("contacts", 3, Ty::Message(".twin.Contact")),
                r("in_contact", 4, Bool),
            ],
            enums: &[],
        },
        Message {
            name: "Damage",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                r("increment_j", 3, Double),
                r("damage_j", 4, Double),
                r("safety_score", 5, Double),
                f("total_damage_j", 6, Double),
                f("experiment_safety_score", 7, Double),
            ],
            enums: &[],
        },
        Message {
            name: "StepChecks",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                f("outside_boundaries", 3, Bool),
                f("too_close", 4, Bool),
                f("actuator_limit", 5, Bool),
                f("min_pair_distance_m", 6, Double),
            ],
            enums: &[],
        },
        Message {
            name: "PowerEvent",
            fields: &[
                f("robot", 1, Uint32),
                f("text", 2, Ty::String),
                f("voltage_v", 3, Double),
            ],
            enums: &[],
        },
        Message {
            name: "Battery",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                r("soc", 3, Double),
                r("voltage_v", 4, Double),
                r("current_a", 5, Double),
                r("charger", 6, Ty::Enum(".twin.ChargerState")),
                r("cut_off", 7, Bool),
                r("reported", 8, Bool),
                r("events", 9, Ty::Message(".twin.PowerEvent")),
            ],
            enums: &[],
        },
        Message {
            name: "StageTimes",
            fields: &[
                f("step", 1, Uint64),
                f("time_s", 2, Double),
                f("sense_s", 3, Double),
                f("control_s", 4, Double),
                f("safety_s", 5, Double),
                f("actuate_s", 6, Double),
                f("physics_s", 7, Double),
                f("score_s", 8, Double),
                f("total_s", 9, Double),
            ],
            enums: &[],
        },
    ],
};

/// The schema data (a `FileDescriptorSet`) of the message `name`
/// (`foxglove.PosesInFrame` or `twin.<Message>`).
#[must_use]
pub fn schema_data(name: &str) -> Vec<u8> {
    if name == "foxglove.PosesInFrame" {
        descriptor_set(&[&TIMESTAMP, &VECTOR3, &QUATERNION, &POSE, &POSES_IN_FRAME])
    } else {
        descriptor_set(&[&TWIN_STEP])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `.proto` text documents the same fields as the descriptors.
    #[test]
    fn the_proto_file_matches_the_descriptors() {
        let text = include_str!("../../proto/twin/step.proto");
        for m in TWIN_STEP.messages {
            assert!(
                text.contains(&format!("message {} {{", m.name)),
                "{}",
                m.name
            );
            for fd in m.fields {
                let line = format!(" {} = {};", fd.name, fd.number);
                assert!(
                    text.contains(&line),
                    "{}.{}: no `{line}` in step.proto",
                    m.name,
                    fd.name
                );
            }
        }
    }

    #[test]
    fn descriptor_sets_are_non_empty_and_differ() {
        let a = schema_data("foxglove.PosesInFrame");
        let b = schema_data("twin.Commands");
        assert!(a.len() > 100 && b.len() > 100 && a != b);
    }
}
