//! The public reader of the twin's own logs: the scene, the run, and the
//! steps as typed [`Frame`](crate::Frame)s. A log cut short (a run killed midway, a
//! truncated copy) reads up to its last complete chunk.

use std::collections::BTreeMap;
use std::path::Path;

use enumset::enum_set;
use mcap::read::{LinearReader, Options, RawMessageStream};
use mcap::records::Record;
use serde::de::DeserializeOwned;
use twin_core::scene::{Scene, SceneError};

use crate::channels::{self, Slot};
use crate::error::ReadError;
use crate::frames::Frames;
use crate::schema::{FORMAT, Log, RunEnd, RunInfo};

/// An open log, read into memory.
pub struct LogReader {
    bytes: Vec<u8>,
    /// The readable part: the whole file, or for a log cut short, up to the
    /// end of its last complete record (a chunk cut midway is not read).
    readable: usize,
    scene_text: String,
    metadata: BTreeMap<String, String>,
    info: RunInfo,
    complete: bool,
}

impl std::fmt::Debug for LogReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogReader")
            .field("bytes", &self.bytes.len())
            .field("scene", &self.info.scene.name)
            .field("complete", &self.complete)
            .finish_non_exhaustive()
    }
}

pub(crate) fn decode<T: DeserializeOwned>(
    slot: Slot,
    step: Option<u64>,
    data: &[u8],
) -> Result<T, ReadError> {
    serde_json::from_slice(data).map_err(|e| ReadError::Message {
        topic: slot.spec().topic,
        step,
        what: e.to_string(),
    })
}

/// A figure of the run's script, as logged.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedFigure {
    /// Simulated time from which it shows (s).
    pub time_s: f64,
    /// The arena rectangle `[x_min, x_max, y_min, y_max]` (m) it covers.
    pub extent_m: [f64; 4],
    /// The image (PNG, transparent where the script drew nothing).
    pub png: Vec<u8>,
}

impl LogReader {
    /// Reads the log at `path`.
    ///
    /// # Errors
    /// The file cannot be read, is not MCAP, or is not a twin log.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, ReadError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(bytes)
    }

    /// Reads a log held in memory.
    ///
    /// # Errors
    /// As [`LogReader::open`].
    pub fn from_bytes(bytes: Vec<u8>) -> Result<Self, ReadError> {
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(ReadError::NotMcap(mcap::McapError::BadMagic));
        }
        let complete = mcap::read::footer(&bytes).is_ok();
        let readable = if complete {
            bytes.len()
        } else {
            complete_records_end(&bytes)
        };
        let mut scene = None;
        let mut metadata = BTreeMap::new();
        let records =
            LinearReader::new_with_options(&bytes[..readable], enum_set!(Options::IgnoreEndMagic))
                .map_err(ReadError::NotMcap)?;
        for record in records {
            match record {
                Ok(Record::Attachment { header, data, .. })
                    if header.name == channels::SCENE_ATTACHMENT =>
                {
                    scene = Some(data.into_owned());
                }
                Ok(Record::Metadata(m)) if m.name == channels::METADATA_NAME => {
                    metadata = m.metadata;
                }
                // The scene and metadata come before the first chunk.
                Ok(Record::Chunk { .. } | Record::DataEnd(_)) => break,
                Ok(_) => {}
                Err(e) if complete => return Err(ReadError::Corrupt(e)),
                Err(_) => break,
            }
        }
        let scene = scene.ok_or(ReadError::Missing("scene attachment (scene.toml)"))?;
        let scene_text = String::from_utf8(scene).map_err(|_| ReadError::SceneText)?;
        let info = read_info(&bytes[..readable], complete)?;
        if !info.format.starts_with(FORMAT) {
            return Err(ReadError::Format {
                found: info.format,
                expected: FORMAT,
            });
        }
        Ok(Self {
            bytes,
            readable,
            scene_text,
            metadata,
            info,
            complete,
        })
    }

    /// The figures the run's script drew (see
    /// [`LogWriter::write_figure`](crate::LogWriter::write_figure)), by time.
    ///
    /// # Errors
    /// A figure's description does not read.
    pub fn figures(&self) -> Result<Vec<LoggedFigure>, ReadError> {
        let mut pngs = BTreeMap::new();
        let mut described = Vec::new();
        let records = LinearReader::new_with_options(
            &self.bytes[..self.readable],
            enum_set!(Options::IgnoreEndMagic),
        )
        .map_err(ReadError::NotMcap)?;
        for record in records {
            match record {
                Ok(Record::Attachment { header, data, .. })
                    if header.name.starts_with(channels::FIGURE_PREFIX) =>
                {
                    pngs.insert(header.name, data.into_owned());
                }
                Ok(Record::Metadata(m)) if m.name == channels::FIGURE_METADATA => {
                    described.push(m.metadata);
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        let bad = |what: String| ReadError::Message {
            topic: channels::FIGURE_METADATA,
            step: None,
            what,
        };
        let mut out = Vec::with_capacity(described.len());
        for m in described {
            let name = m
                .get("attachment")
                .ok_or_else(|| bad("no attachment".into()))?;
            let Some(png) = pngs.remove(name) else {
                continue; // cut short between the two records
            };
            let log_time_ns: u64 = m
                .get("log_time_ns")
                .and_then(|t| t.parse().ok())
                .ok_or_else(|| bad(format!("{name}: no log_time_ns")))?;
            let extent_m: [f64; 4] = m
                .get("extent_m")
                .and_then(|e| serde_json::from_str(e).ok())
                .ok_or_else(|| bad(format!("{name}: no extent_m")))?;
            out.push(LoggedFigure {
                time_s: log_time_ns as f64 * 1e-9,
                extent_m,
                png,
            });
        }
        out.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        Ok(out)
    }

    /// The scene file of the run, byte for byte.
    #[must_use]
    pub fn scene_text(&self) -> &str {
        &self.scene_text
    }

    /// The scene, parsed again from its text.
    ///
    /// # Errors
    /// The scene does not parse with this version of the twin.
    pub fn scene(&self) -> Result<Scene, SceneError> {
        Scene::parse(&self.scene_text, &self.info.scene.file)
    }

    /// The `twin.run` metadata record (format, scene, seed, ...).
    #[must_use]
    pub fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// What was run: arena, obstacles, chargers, robots, model, settings.
    #[must_use]
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// Whether the file is whole (it has its footer); a log cut short reads
    /// up to its last complete chunk and has no end.
    #[must_use]
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// The steps, in order.
    #[must_use]
    pub fn frames(&self) -> Frames<'_> {
        let cut = (self.readable < self.bytes.len()).then(|| {
            format!(
                "the log is cut short inside a record at byte {} of {}",
                self.readable,
                self.bytes.len()
            )
        });
        Frames::new(
            stream(&self.bytes[..self.readable]).ok(),
            &self.info,
            self.complete,
            cut,
        )
    }

    /// Reads every frame and returns the end of the run (`None` if the log
    /// was cut short) and the check events.
    ///
    /// # Errors
    /// A frame does not read.
    pub fn end(&self) -> Result<(Option<RunEnd>, Vec<Log>), ReadError> {
        let mut frames = self.frames();
        for f in frames.by_ref() {
            f?;
        }
        Ok(frames.into_end())
    }
}

/// The messages of `bytes` (a log, or its readable part).
fn stream(bytes: &[u8]) -> Result<RawMessageStream<'_>, ReadError> {
    RawMessageStream::new_with_options(bytes, enum_set!(Options::IgnoreEndMagic))
        .map_err(ReadError::NotMcap)
}

/// The `/twin/run` message: the first one of a log.
fn read_info(bytes: &[u8], complete: bool) -> Result<RunInfo, ReadError> {
    let mut stream = stream(bytes)?;
    while let Some(m) = stream.next() {
        let m = match m {
            Ok(m) => m,
            Err(e) if complete => return Err(ReadError::Corrupt(e)),
            Err(_) => break,
        };
        let topic = stream.get_channel(m.header.channel_id);
        if topic.is_some_and(|c| c.topic == channels::RUN.topic) {
            return decode(Slot::Run, None, &m.data);
        }
    }
    Err(ReadError::Missing("/twin/run message"))
}

/// Where the last complete record of a log cut short ends: MCAP records are
/// an opcode, a little-endian `u64` length and that many bytes.
fn complete_records_end(bytes: &[u8]) -> usize {
    let mut pos = mcap::MAGIC.len();
    while let Some(len) = bytes.get(pos + 1..pos + 9) {
        let len = u64::from_le_bytes(len.try_into().unwrap_or([0xff; 8]));
        match usize::try_from(len)
            .ok()
            .and_then(|l| (pos + 9).checked_add(l))
        {
            Some(end) if end <= bytes.len() => pos = end,
            _ => break,
        }
    }
    pos
}
