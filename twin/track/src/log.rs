//! [`PoseLog`]: tracked frames to an MCAP file, one JSON message per frame.
//!
//! One channel, [`POSES_TOPIC`] (`/track/poses`), message encoding `json`, schema
//! `twin.track.TrackedFrame` (encoding `jsonschema`, [`POSES_SCHEMA`]). Each message is
//! [`TrackedFrame::to_log_json`]: `{"frame", "t_s", "poses": {"<id>": {"x", "y", "theta",
//! "side_px", "residual_m", "refined"}}, "missing": [ids], "arena"}`; log and publish time
//! are the frame's `t_s` in nanoseconds. The channel's metadata names the source. Written
//! with the `mcap` crate directly (twin-record's writer was not committed when this was
//! written); chunks are uncompressed.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::error::{Result, TrackError};
use crate::output::TrackedFrame;

/// The poses channel's topic.
pub const POSES_TOPIC: &str = "/track/poses";

/// JSON Schema of one message.
pub const POSES_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "twin.track.TrackedFrame",
  "type": "object",
  "required": ["frame", "t_s", "poses", "missing", "arena"],
  "properties": {
    "frame": {"type": "integer", "description": "frame index in the source, from 0"},
    "t_s": {"type": "number", "description": "capture time, s from the start of the source"},
    "poses": {
      "type": "object",
      "description": "robots seen, keyed by id (= marker id); arena frame, m and rad",
      "additionalProperties": {
        "type": "object",
        "required": ["x", "y", "theta"],
        "properties": {
          "x": {"type": "number"}, "y": {"type": "number"}, "theta": {"type": "number"},
          "side_px": {"type": "number", "description": "marker side in the image"},
          "residual_m": {"type": "number", "description": "RMS corner misfit to the square"},
          "refined": {"type": "boolean", "description": "sub-pixel edge fit succeeded"}
        }
      }
    },
    "missing": {"type": "array", "items": {"type": "integer"}, "description": "expected robots not seen"},
    "arena": {"enum": ["fitted", "held", "unknown"], "description": "where the image-to-arena map came from"}
  }
}"#;

/// An open MCAP pose log.
pub struct PoseLog {
    writer: mcap::Writer<BufWriter<File>>,
    channel_id: u16,
    messages: u32,
    path: String,
}

impl PoseLog {
    /// Creates (or truncates) `path`; `source_name` goes into the channel metadata.
    pub fn create(path: &Path, source_name: &str) -> Result<PoseLog> {
        let path_s = path.display().to_string();
        let bad = |reason: String| TrackError::Log {
            path: path_s.clone(),
            reason,
        };
        let file = File::create(path).map_err(|e| bad(e.to_string()))?;
        let options = mcap::WriteOptions::new()
            .compression(None)
            .profile("twin-track");
        let mut writer = options
            .create(BufWriter::new(file))
            .map_err(|e| bad(e.to_string()))?;
        let schema_id = writer
            .add_schema(
                "twin.track.TrackedFrame",
                "jsonschema",
                POSES_SCHEMA.as_bytes(),
            )
            .map_err(|e| bad(e.to_string()))?;
        let metadata = BTreeMap::from([
            ("source".to_string(), source_name.to_string()),
            (
                "frame".to_string(),
                "arena: m, rad, x right, y up, origin at the centre".to_string(),
            ),
        ]);
        let channel_id = writer
            .add_channel(schema_id, POSES_TOPIC, "json", &metadata)
            .map_err(|e| bad(e.to_string()))?;
        Ok(PoseLog {
            writer,
            channel_id,
            messages: 0,
            path: path_s,
        })
    }

    /// Appends one frame.
    pub fn write(&mut self, frame: &TrackedFrame) -> Result<()> {
        let data = frame.to_log_json().to_string();
        let time_ns = (frame.t_s.max(0.0) * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_id,
            sequence: self.messages,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.writer
            .write_to_known_channel(&header, data.as_bytes())
            .map_err(|e| TrackError::Log {
                path: self.path.clone(),
                reason: e.to_string(),
            })?;
        self.messages += 1;
        Ok(())
    }

    /// Writes the summary and closes the file; returns the number of messages.
    pub fn finish(mut self) -> Result<u32> {
        self.writer.finish().map_err(|e| TrackError::Log {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        Ok(self.messages)
    }
}
