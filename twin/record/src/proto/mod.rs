//! Protobuf for the per-step channels. The schemas are the `.proto` files in
//! `twin/record/proto` (`twin/step.proto`, the twin's messages, and
//! Foxglove's `PosesInFrame`), compiled by `build.rs`: the
//! `FileDescriptorSet`s written into the log and the message types the
//! codecs encode and decode with both come from them.

pub mod codec;
#[cfg(test)]
mod docs;

pub use codec::WireError;

/// The message types generated from `proto/` (prost).
#[allow(dead_code, clippy::all, clippy::pedantic)]
pub(crate) mod pb {
    pub mod twin {
        include!(concat!(env!("OUT_DIR"), "/twin.rs"));
    }
    pub mod foxglove {
        include!(concat!(env!("OUT_DIR"), "/foxglove.rs"));
    }
}

/// `twin/step.proto` as a `FileDescriptorSet`.
const TWIN_STEP: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/twin_step.fds"));
/// `foxglove/PosesInFrame.proto` and its imports as a `FileDescriptorSet`.
const FOXGLOVE_POSES: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/foxglove_poses.fds"));

/// The schema data (a `FileDescriptorSet`: the file that declares the
/// message and its imports) of the message `name` (`foxglove.PosesInFrame`
/// or `twin.<Message>`), or `None` for a message no `.proto` declares.
#[must_use]
pub fn schema_data(name: &str) -> Option<&'static [u8]> {
    let (package, message) = name.rsplit_once('.')?;
    [TWIN_STEP, FOXGLOVE_POSES]
        .into_iter()
        .find(|fds| declares(fds, package, message))
}

/// Whether the set `fds` declares the top-level message `package.message`.
fn declares(fds: &[u8], package: &str, message: &str) -> bool {
    use prost::Message;
    prost_types::FileDescriptorSet::decode(fds).is_ok_and(|set| {
        set.file
            .iter()
            .filter(|f| f.package() == package)
            .flat_map(|f| &f.message_type)
            .any(|m| m.name() == message)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_schema_comes_with_its_own_file_and_imports() {
        use prost::Message;
        let files = |name: &str| -> Vec<String> {
            let fds = schema_data(name).unwrap_or_else(|| panic!("no schema for {name}"));
            let set = prost_types::FileDescriptorSet::decode(fds).unwrap();
            set.file.iter().map(|f| f.name().to_string()).collect()
        };
        assert_eq!(files("twin.Commands"), ["twin/step.proto"]);
        let mut poses = files("foxglove.PosesInFrame");
        poses.sort();
        assert_eq!(
            poses,
            [
                "foxglove/Pose.proto",
                "foxglove/PosesInFrame.proto",
                "foxglove/Quaternion.proto",
                "foxglove/Vector3.proto",
                "google/protobuf/timestamp.proto",
            ]
        );
        assert_eq!(schema_data("twin.NoSuchMessage"), None);
        assert_eq!(schema_data("foxglove.Log"), None);
        assert_eq!(schema_data("RobotState"), None);
    }
}
