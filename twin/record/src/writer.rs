//! The MCAP writer: one log per run, chunked and flushed as it goes so that
//! a run killed midway leaves a log that reads up to its last chunk.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use serde::Serialize;
use twin_core::pipeline::{RunSummary, StepRecord};
use twin_core::scene::Scene;

use crate::arena::scene_update;
use crate::channels::{self, Slot};
use crate::encoded::EncodedStep;
use crate::error::WriteError;
use crate::frame::StepMessages;
use crate::schema::{Log, LogLevel, RunEnd, RunInfo, Time, seconds_to_ns};

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compression {
    /// Uncompressed chunks.
    None,
    /// LZ4 frames (fast).
    Lz4,
    /// Zstandard, single-threaded (smaller).
    Zstd,
}

/// How a log is written. Every choice is deterministic: the same run gives
/// the same bytes (apart from `/twin/timing`, which is wall-clock).
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use]
pub struct LogOptions {
    pub compression: Compression,
    /// A chunk is closed and the file flushed at least every this much
    /// simulated time (s)...
    pub flush_every_s: f64,
    /// ...or when this many message bytes have gone into the chunk.
    pub chunk_bytes: usize,
    /// Write the wall-clock stage timings (`/twin/timing`).
    pub stage_times: bool,
}

impl Default for LogOptions {
    fn default() -> Self {
        Self {
            compression: Compression::None,
            flush_every_s: 1.0,
            chunk_bytes: 1 << 20,
            stage_times: true,
        }
    }
}

impl LogOptions {
    /// Without the wall-clock stage timings: the log is then bit-identical
    /// for the same scene and seed.
    pub fn without_stage_times(mut self) -> Self {
        self.stage_times = false;
        self
    }

    /// With another compression.
    pub fn compression(mut self, compression: Compression) -> Self {
        self.compression = compression;
        self
    }
}

/// Writes the log of one run.
pub struct LogWriter<W: Write + Seek = BufWriter<File>> {
    mcap: Option<Writer<W>>,
    info: RunInfo,
    /// MCAP channel id of each [`channels::ALL`] entry.
    ids: [u16; channels::ALL.len()],
    /// The buffer of JSON messages.
    json: Vec<u8>,
    /// The buffer of the last step written by [`LogWriter::write_step`].
    encoded: EncodedStep,
    options: LogOptions,
    flush_every_steps: u64,
    steps_in_chunk: u64,
    bytes_in_chunk: usize,
    steps_written: u64,
}

impl LogWriter<BufWriter<File>> {
    /// Creates the log file at `path` for the run `info` of `scene` (whose
    /// file is attached byte for byte).
    ///
    /// # Errors
    /// The file cannot be created, or the first records cannot be written.
    pub fn create(
        path: &Path,
        scene: &Scene,
        info: RunInfo,
        options: LogOptions,
    ) -> Result<Self, WriteError> {
        let file = File::create(path).map_err(|source| WriteError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(
            BufWriter::with_capacity(256 << 10, file),
            scene,
            info,
            options,
        )
    }
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts a log on `out`: the scene attachment, the metadata, the
    /// channels, and the start messages (`/twin/run`, `/twin/arena`),
    /// flushed.
    ///
    /// # Errors
    /// Writing fails.
    pub fn new(
        out: W,
        scene: &Scene,
        info: RunInfo,
        options: LogOptions,
    ) -> Result<Self, WriteError> {
        let compression = match options.compression {
            Compression::None => None,
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
        };
        let opts = WriteOptions::new()
            .profile(channels::PROFILE)
            .compression(compression)
            // Chunks are closed by this writer, at step boundaries only.
            .chunk_size(None)
            .compression_threads(0)
            .calculate_data_section_crc(false);
        let mut mcap = Writer::with_options(out, opts)?;
        mcap.attach(&Attachment {
            log_time: 0,
            create_time: 0,
            name: channels::SCENE_ATTACHMENT.to_string(),
            media_type: channels::SCENE_MEDIA_TYPE.to_string(),
            data: scene.source.as_bytes().into(),
        })?;
        mcap.write_metadata(&Metadata {
            name: channels::METADATA_NAME.to_string(),
            metadata: metadata(&info),
        })?;
        let mut ids = [0u16; channels::ALL.len()];
        for (id, c) in ids.iter_mut().zip(channels::ALL) {
            let enc = c.encoding;
            let schema = mcap.add_schema(c.schema_name, enc.schema_encoding(), &c.schema_data())?;
            *id = mcap.add_channel(schema, c.topic, enc.message_encoding(), &BTreeMap::new())?;
        }
        let flush_every_steps = (options.flush_every_s / info.dt_s).round().max(1.0) as u64;
        let mut w = Self {
            mcap: Some(mcap),
            ids,
            json: Vec::with_capacity(64 << 10),
            encoded: EncodedStep::default(),
            options,
            flush_every_steps,
            steps_in_chunk: 0,
            bytes_in_chunk: 0,
            steps_written: 0,
            info,
        };
        let info = w.info.clone();
        w.put(Slot::Run, 0, 0, &info)?;
        w.put(Slot::Arena, 0, 0, &scene_update(&info))?;
        w.flush()?;
        Ok(w)
    }

    /// The run being logged.
    #[must_use]
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// Steps written so far.
    #[must_use]
    pub fn steps_written(&self) -> u64 {
        self.steps_written
    }

    fn mcap(&mut self) -> Result<&mut Writer<W>, WriteError> {
        self.mcap.as_mut().ok_or(WriteError::Closed)
    }

    /// Encodes `msg` as JSON and writes it on the channel of `slot`.
    fn put(
        &mut self,
        slot: Slot,
        sequence: u64,
        log_time_ns: u64,
        msg: &impl Serialize,
    ) -> Result<(), WriteError> {
        self.json.clear();
        serde_json::to_writer(&mut self.json, msg).map_err(|source| WriteError::Encode {
            topic: slot.spec().topic,
            source,
        })?;
        self.emit(slot, sequence, log_time_ns)
    }

    /// Writes the JSON message in the buffer on the channel of `slot`.
    fn emit(&mut self, slot: Slot, sequence: u64, log_time_ns: u64) -> Result<(), WriteError> {
        let Self {
            mcap, ids, json, ..
        } = self;
        write_message(mcap, ids, slot, sequence, log_time_ns, json)?;
        self.bytes_in_chunk += self.json.len();
        Ok(())
    }

    /// Closes the current chunk and flushes the file.
    ///
    /// # Errors
    /// Writing fails.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.mcap()?.flush()?;
        self.steps_in_chunk = 0;
        self.bytes_in_chunk = 0;
        Ok(())
    }

    /// Writes one step.
    ///
    /// # Errors
    /// Writing fails; the writer is closed after a failure.
    pub fn write_record(&mut self, record: &StepRecord) -> Result<(), WriteError> {
        let messages = StepMessages::from_record(record, &self.info);
        self.write_step(&messages)
    }

    /// Writes one step's messages (from [`StepMessages::from_record`], or
    /// read from another log).
    ///
    /// # Errors
    /// Writing fails; the writer is closed after a failure.
    pub fn write_step(&mut self, m: &StepMessages<'_>) -> Result<(), WriteError> {
        let mut encoded = std::mem::take(&mut self.encoded);
        encoded.encode(m, self.options.stage_times);
        let r = self.write_encoded(&encoded);
        self.encoded = encoded;
        r
    }

    /// Writes one step encoded by [`EncodedStep::encode`] (possibly on
    /// another thread).
    ///
    /// # Errors
    /// Writing fails; the writer is closed after a failure.
    pub fn write_encoded(&mut self, step: &EncodedStep) -> Result<(), WriteError> {
        let (k, t) = (step.step, step.log_time_ns);
        for (slot, bytes) in step.messages() {
            write_message(&mut self.mcap, &self.ids, slot, k, t, bytes)?;
            self.bytes_in_chunk += bytes.len();
        }
        self.steps_written += 1;
        self.steps_in_chunk += 1;
        if self.steps_in_chunk >= self.flush_every_steps
            || self.bytes_in_chunk >= self.options.chunk_bytes
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes an image of what the run's script drew on its figure, as the
    /// testbed's projector shows it on the arena: a PNG attachment
    /// ([`channels::FIGURE_PREFIX`]`<log time>.png`) and a metadata record
    /// [`channels::FIGURE_METADATA`] with its time and the arena extent
    /// `[x_min, x_max, y_min, y_max]` (m) it covers.
    ///
    /// # Errors
    /// Writing fails.
    pub fn write_figure(
        &mut self,
        log_time_ns: u64,
        extent_m: [f64; 4],
        png: &[u8],
    ) -> Result<(), WriteError> {
        let name = format!("{}{log_time_ns:020}.png", channels::FIGURE_PREFIX);
        let mcap = self.mcap()?;
        mcap.attach(&Attachment {
            log_time: log_time_ns,
            create_time: log_time_ns,
            name: name.clone(),
            media_type: "image/png".to_string(),
            data: png.into(),
        })?;
        mcap.write_metadata(&Metadata {
            name: channels::FIGURE_METADATA.to_string(),
            metadata: BTreeMap::from([
                ("attachment".to_string(), name),
                ("log_time_ns".to_string(), log_time_ns.to_string()),
                (
                    "extent_m".to_string(),
                    serde_json::to_string(&extent_m).expect("numbers serialize"),
                ),
            ]),
        })?;
        Ok(())
    }

    /// Whether the stage timings are written.
    #[must_use]
    pub fn writes_stage_times(&self) -> bool {
        self.options.stage_times
    }

    /// Writes the end of the run (the check events and the summary) and
    /// finishes the file (summary section, footer).
    ///
    /// # Errors
    /// Writing fails.
    pub fn finish(mut self, summary: &RunSummary) -> Result<W, WriteError> {
        let end = RunEnd::new(summary);
        let t = seconds_to_ns(end.sim_time_s);
        let k = end.steps;
        for event in check_events(&end, &self.info.scene.file, t) {
            self.put(Slot::CheckEvents, k, t, &event)?;
        }
        self.put(Slot::Summary, k, t, &end)?;
        let mut mcap = self.mcap.take().ok_or(WriteError::Closed)?;
        mcap.finish()?;
        let mut out = mcap.into_inner();
        out.flush().map_err(|e| WriteError::Mcap(e.into()))?;
        Ok(out)
    }
}

/// Writes `bytes` on the channel of `slot`; closes the writer on failure.
fn write_message<W: Write + Seek>(
    mcap: &mut Option<Writer<W>>,
    ids: &[u16; channels::ALL.len()],
    slot: Slot,
    sequence: u64,
    log_time_ns: u64,
    bytes: &[u8],
) -> Result<(), WriteError> {
    let header = MessageHeader {
        channel_id: ids[slot as usize],
        sequence: sequence as u32,
        log_time: log_time_ns,
        publish_time: log_time_ns,
    };
    let w = mcap.as_mut().ok_or(WriteError::Closed)?;
    if let Err(e) = w.write_to_known_channel(&header, bytes) {
        *mcap = None;
        return Err(e.into());
    }
    Ok(())
}

/// The `twin.run` metadata record: a few strings for tools that do not
/// read messages (`mcap info`, Foxglove's metadata panel).
fn metadata(info: &RunInfo) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("format".into(), info.format.clone()),
        ("twin_version".into(), info.twin_version.clone()),
        ("scene".into(), info.scene.name.clone()),
        ("scene_file".into(), info.scene.file.clone()),
        ("scene_sha256".into(), info.scene.sha256.clone()),
        ("seed".into(), info.seed.to_string()),
        ("dt_s".into(), info.dt_s.to_string()),
        ("steps".into(), info.steps.to_string()),
        ("robots".into(), info.robots.len().to_string()),
    ])
}

/// The end-of-run check events: each error and warning of the verdict,
/// then its message.
#[must_use]
pub fn check_events(end: &RunEnd, file: &str, log_time_ns: u64) -> Vec<Log> {
    let v = &end.verdict;
    let event = |level, message: &str| Log {
        timestamp: Time::from_ns(log_time_ns),
        level,
        message: message.to_string(),
        name: "twin.checks".to_string(),
        file: file.to_string(),
        line: 0,
    };
    let mut out: Vec<Log> = v.errors.iter().map(|e| event(LogLevel::Error, e)).collect();
    out.extend(v.warnings.iter().map(|w| event(LogLevel::Warning, w)));
    let level = if v.passed {
        LogLevel::Info
    } else {
        LogLevel::Error
    };
    out.push(event(level, &v.message));
    out
}
