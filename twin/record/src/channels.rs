//! The log's channels: topic, schema, encoding and when each is written.
//! The table is documented in `docs/recording.md`; the schemas are the JSON
//! Schema files in `twin/record/schemas/` and the protobuf files in
//! `twin/record/proto/`.

/// How a channel's messages and schema are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// JSON messages, JSON Schema (`twin/record/schemas/<name>.json`): the
    /// channels written once.
    Json,
    /// Protobuf messages, a `FileDescriptorSet` schema
    /// (`twin/record/proto/`): the per-step channels, fast to write.
    Protobuf,
}

impl Encoding {
    /// The MCAP message encoding.
    #[must_use]
    pub fn message_encoding(self) -> &'static str {
        match self {
            Encoding::Json => "json",
            Encoding::Protobuf => "protobuf",
        }
    }

    /// The MCAP schema encoding.
    #[must_use]
    pub fn schema_encoding(self) -> &'static str {
        match self {
            Encoding::Json => "jsonschema",
            Encoding::Protobuf => "protobuf",
        }
    }
}

/// When a channel gets messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cadence {
    /// One message, at the start (log time 0).
    Start,
    /// One message per step, log time `t_k`, sequence `k` (`/twin/battery`:
    /// only in some steps, see its schema).
    Step,
    /// At the end of the run (absent if it was cut short).
    End,
}

/// One channel of the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    pub encoding: Encoding,
    /// The JSON Schema text of a JSON channel (empty for protobuf ones).
    json_schema: &'static str,
    pub cadence: Cadence,
}

impl ChannelSpec {
    /// The schema data as MCAP holds it: JSON Schema text, or a protobuf
    /// `FileDescriptorSet`.
    #[must_use]
    pub fn schema_data(&self) -> Vec<u8> {
        match self.encoding {
            Encoding::Json => self.json_schema.as_bytes().to_vec(),
            Encoding::Protobuf => crate::proto::schema_data(self.schema_name)
                .unwrap_or_else(|| {
                    panic!(
                        "{}: no message {} in twin/record/proto",
                        self.topic, self.schema_name
                    )
                })
                .to_vec(),
        }
    }
}

macro_rules! channel {
    ($name:ident, $topic:literal, $schema:literal, json, $cadence:ident) => {
        #[doc = concat!("`", $topic, "` (`", $schema, "`, JSON).")]
        pub const $name: ChannelSpec = ChannelSpec {
            topic: $topic,
            schema_name: $schema,
            encoding: Encoding::Json,
            json_schema: include_str!(concat!("../schemas/", $schema, ".json")),
            cadence: Cadence::$cadence,
        };
    };
    ($name:ident, $topic:literal, $schema:literal, protobuf, $cadence:ident) => {
        #[doc = concat!("`", $topic, "` (`", $schema, "`, protobuf).")]
        pub const $name: ChannelSpec = ChannelSpec {
            topic: $topic,
            schema_name: $schema,
            encoding: Encoding::Protobuf,
            json_schema: "",
            cadence: Cadence::$cadence,
        };
    };
}

channel!(RUN, "/twin/run", "twin.RunInfo", json, Start);
channel!(ARENA, "/twin/arena", "foxglove.SceneUpdate", json, Start);
channel!(
    TRUE_POSES,
    "/twin/poses/true",
    "foxglove.PosesInFrame",
    protobuf,
    Step
);
channel!(
    OBSERVED_POSES,
    "/twin/poses/observed",
    "foxglove.PosesInFrame",
    protobuf,
    Step
);
channel!(STATE, "/twin/state", "twin.RobotState", protobuf, Step);
channel!(COMMANDS, "/twin/commands", "twin.Commands", protobuf, Step);
channel!(BARRIER, "/twin/barrier", "twin.Barrier", protobuf, Step);
channel!(CONTACTS, "/twin/contacts", "twin.Contacts", protobuf, Step);
channel!(DAMAGE, "/twin/damage", "twin.Damage", protobuf, Step);
channel!(CHECKS, "/twin/checks", "twin.StepChecks", protobuf, Step);
channel!(TIMING, "/twin/timing", "twin.StageTimes", protobuf, Step);
channel!(
    CHECK_EVENTS,
    "/twin/checks/events",
    "foxglove.Log",
    json,
    End
);
channel!(SUMMARY, "/twin/summary", "twin.RunEnd", json, End);
channel!(BATTERY, "/twin/battery", "twin.Battery", protobuf, Step);

/// Every channel, in the order they are registered (their MCAP channel ids
/// are 1, 2, ... in this order). `/twin/battery` came last, so the older
/// channels keep their ids.
pub const ALL: [ChannelSpec; 14] = [
    RUN,
    ARENA,
    TRUE_POSES,
    OBSERVED_POSES,
    STATE,
    COMMANDS,
    BARRIER,
    CONTACTS,
    DAMAGE,
    CHECKS,
    TIMING,
    CHECK_EVENTS,
    SUMMARY,
    BATTERY,
];

/// Index of a channel in [`ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Slot {
    Run = 0,
    Arena,
    TruePoses,
    ObservedPoses,
    State,
    Commands,
    Barrier,
    Contacts,
    Damage,
    Checks,
    Timing,
    CheckEvents,
    Summary,
    Battery,
}

impl Slot {
    pub(crate) const ALL: [Slot; 14] = [
        Slot::Run,
        Slot::Arena,
        Slot::TruePoses,
        Slot::ObservedPoses,
        Slot::State,
        Slot::Commands,
        Slot::Barrier,
        Slot::Contacts,
        Slot::Damage,
        Slot::Checks,
        Slot::Timing,
        Slot::CheckEvents,
        Slot::Summary,
        Slot::Battery,
    ];

    /// The slot of `topic`, if it is one of the twin's.
    pub(crate) fn of_topic(topic: &str) -> Option<Slot> {
        ALL.iter()
            .position(|c| c.topic == topic)
            .map(|i| Slot::ALL[i])
    }

    pub(crate) fn spec(self) -> &'static ChannelSpec {
        &ALL[self as usize]
    }
}

/// The MCAP metadata record's name (string pairs: format, scene, seed, ...).
pub const METADATA_NAME: &str = "twin.run";
/// The attachment holding the scene file, byte for byte.
pub const SCENE_ATTACHMENT: &str = "scene.toml";

/// Name prefix of the attachments holding a script's figure (PNG).
pub const FIGURE_PREFIX: &str = "figure/";

/// Name of the metadata record that describes each figure attachment.
pub const FIGURE_METADATA: &str = "twin.figure";
/// Its media type.
pub const SCENE_MEDIA_TYPE: &str = "application/toml";
/// The MCAP header's profile.
pub const PROFILE: &str = "twin";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_json_schema_is_json_with_its_name_as_title() {
        for c in ALL.iter().filter(|c| c.encoding == Encoding::Json) {
            let v: serde_json::Value = serde_json::from_str(c.json_schema)
                .unwrap_or_else(|e| panic!("{} is not JSON: {e}", c.schema_name));
            assert_eq!(v["title"], c.schema_name);
            assert_eq!(v["type"], "object");
        }
    }

    #[test]
    fn every_protobuf_schema_is_declared_in_the_proto_files() {
        for c in ALL.iter().filter(|c| c.encoding == Encoding::Protobuf) {
            assert!(
                crate::proto::schema_data(c.schema_name).is_some(),
                "{}: {} is in no .proto",
                c.topic,
                c.schema_name
            );
        }
    }

    #[test]
    fn slots_match_the_table() {
        for (i, s) in Slot::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i);
            assert_eq!(Slot::of_topic(ALL[i].topic), Some(*s));
        }
        assert_eq!(Slot::of_topic("/other"), None);
    }
}
