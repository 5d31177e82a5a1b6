//! The registry: which physical robot is which. A TOML file maps each robot's MAC
//! (its identity during registration) to its robot id in the twin's scene and,
//! optionally, to the ports msgType 44 names.
//!
//! ```toml
//! [[robots]]
//! mac = "02:47:52:00:00:00"   # the robot's WiFi MAC
//! id = 3                      # the scene's robot id
//! send_to = 4999              # optional: port it sends to (default: the bridge's port)
//! receive_on = 4998           # optional: port it listens on (default 4998)
//! ```

use std::collections::BTreeSet;
use std::path::Path;

use firmware::MacAddress;
use firmware::robot::DEFAULT_LISTEN_PORT;
use serde::Deserialize;

/// One registered robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RegistryEntry {
    /// The robot's MAC.
    pub mac: MacAddress,
    /// Its robot id in the scene.
    pub id: u32,
    /// The port on the bridge's host it is told to send to (`send_to`); `None`: the
    /// bridge's own port.
    pub send_to_port: Option<u16>,
    /// The port it is told to listen on (`receive_on`).
    pub receive_on_port: u16,
}

/// The registered robots, sorted by id.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Registry {
    entries: Vec<RegistryEntry>,
}

/// A registry that cannot be used, with the place and the field.
#[derive(Debug, thiserror::Error)]
pub enum RegistryError {
    /// The file cannot be read.
    #[error("{file}: cannot read the registry: {source}")]
    Io {
        /// The file.
        file: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML of the right shape (the message names the line, column and field).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// Two entries share a MAC or an id.
    #[error("{file}: robots[{index}]: `{field}` {value} is already used by robots[{first}]")]
    Duplicate {
        /// The file.
        file: String,
        /// `mac` or `id`.
        field: &'static str,
        /// The repeated value.
        value: String,
        /// The entry that repeats it.
        index: usize,
        /// The entry that used it first.
        first: usize,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    robots: Vec<RawEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawEntry {
    #[serde(deserialize_with = "mac")]
    mac: MacAddress,
    id: u32,
    #[serde(default)]
    send_to: Option<u16>,
    #[serde(default)]
    receive_on: Option<u16>,
}

fn mac<'de, D: serde::Deserializer<'de>>(d: D) -> Result<MacAddress, D::Error> {
    let text = String::deserialize(d)?;
    text.parse()
        .map_err(|e| serde::de::Error::custom(format!("{text:?}: {e}")))
}

impl Registry {
    /// Reads a registry file.
    pub fn load(path: &Path) -> Result<Registry, RegistryError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| RegistryError::Io {
            file: file.clone(),
            source,
        })?;
        Registry::parse(&text, &file)
    }

    /// Parses a registry's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Registry, RegistryError> {
        let raw: RawFile = toml::from_str(text).map_err(|e| RegistryError::Parse {
            file: file.to_string(),
            message: e.to_string(),
        })?;
        Registry::from_raw(raw.robots, file)
    }

    pub(crate) fn from_raw(raw: Vec<RawEntry>, file: &str) -> Result<Registry, RegistryError> {
        let entries = raw
            .into_iter()
            .map(|r| RegistryEntry {
                mac: r.mac,
                id: r.id,
                send_to_port: r.send_to,
                receive_on_port: r.receive_on.unwrap_or(DEFAULT_LISTEN_PORT),
            })
            .collect();
        Registry::new(entries).map_err(|mut e| {
            if let RegistryError::Duplicate { file: f, .. } = &mut e {
                *f = file.to_string();
            }
            e
        })
    }

    /// A registry of these entries; MACs and ids must be unique.
    pub fn new(mut entries: Vec<RegistryEntry>) -> Result<Registry, RegistryError> {
        let mut macs = Vec::<MacAddress>::new();
        let mut ids = BTreeSet::new();
        for (index, e) in entries.iter().enumerate() {
            let dup = |field, value: String, first| RegistryError::Duplicate {
                file: "<registry>".into(),
                field,
                value,
                index,
                first,
            };
            if let Some(first) = macs.iter().position(|m| *m == e.mac) {
                return Err(dup("mac", e.mac.to_string(), first));
            }
            if !ids.insert(e.id) {
                let first = entries.iter().position(|o| o.id == e.id).unwrap_or(0);
                return Err(dup("id", e.id.to_string(), first));
            }
            macs.push(e.mac);
        }
        entries.sort_by_key(|e| e.id);
        Ok(Registry { entries })
    }

    /// The robots of an in-process emulator: emulated robot `i` (MAC
    /// [`gritsbot_emu::mac_for_index`]`(i)`) is scene robot `ids[i]`.
    pub fn for_emulator(ids: &[u32]) -> Result<Registry, RegistryError> {
        Registry::new(
            ids.iter()
                .enumerate()
                .map(|(i, &id)| RegistryEntry {
                    mac: gritsbot_emu::mac_for_index(i),
                    id,
                    send_to_port: None,
                    receive_on_port: DEFAULT_LISTEN_PORT,
                })
                .collect(),
        )
    }

    /// Every entry, sorted by id.
    #[must_use]
    pub fn entries(&self) -> &[RegistryEntry] {
        &self.entries
    }

    /// How many robots.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether it lists no robot.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The index (in [`entries`](Self::entries)) of the robot with this MAC.
    #[must_use]
    pub fn index_of_mac(&self, mac: &MacAddress) -> Option<usize> {
        self.entries.iter().position(|e| e.mac == *mac)
    }

    /// The index of the robot with this scene id.
    #[must_use]
    pub fn index_of_id(&self, id: u32) -> Option<usize> {
        self.entries.binary_search_by_key(&id, |e| e.id).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_entries_with_defaults_sorted_by_id() {
        let r = Registry::parse(
            "[[robots]]\nmac = \"02:47:52:00:00:01\"\nid = 7\nsend_to = 5000\n\
             [[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 2\n",
            "r.toml",
        )
        .unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r.entries()[0].id, 2);
        assert_eq!(r.entries()[0].receive_on_port, 4998);
        assert_eq!(r.entries()[0].send_to_port, None);
        assert_eq!(r.entries()[1].send_to_port, Some(5000));
        assert_eq!(r.index_of_id(7), Some(1));
        assert_eq!(
            r.index_of_mac(&"02:47:52:00:00:00".parse().unwrap()),
            Some(0)
        );
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let e = Registry::parse("[[robots]]\nmac = \"nope\"\nid = 1\n", "r.toml").unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("r.toml:"), "{text}");
        assert!(text.contains("mac") && text.contains("line 2"), "{text}");
        let e = Registry::parse(
            "[[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 1\nport = 3\n",
            "r.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("port"), "{e}");
        let e = Registry::parse(
            "[[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 1\n\
             [[robots]]\nmac = \"02:47:52:00:00:01\"\nid = 1\n",
            "r.toml",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.toml: robots[1]: `id` 1 is already used by robots[0]"
        );
        let e = Registry::parse(
            "[[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 1\n\
             [[robots]]\nmac = \"02:47:52:00:00:00\"\nid = 2\n",
            "r.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("`mac` 02:47:52:00:00:00"), "{e}");
    }

    #[test]
    fn emulator_registry_uses_the_emulators_macs() {
        let r = Registry::for_emulator(&[4, 9]).unwrap();
        assert_eq!(r.entries()[1].mac, gritsbot_emu::mac_for_index(1));
        assert_eq!(r.entries()[1].id, 9);
    }
}
