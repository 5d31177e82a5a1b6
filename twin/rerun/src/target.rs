//! Where a recording goes: an `.rrd` file, a viewer spawned for it, or a
//! viewer already running. Recordings are deterministic: the recording id
//! comes from the run, and rerun's wall-clock `log_time` timeline is off.

use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::path::PathBuf;
use std::time::Duration;

use re_sdk::log::ChunkBatcherConfig;
use re_sdk::sink::{FileSink, GrpcSink, LogSink};
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use twin_record::schema::RunInfo;

use crate::error::RerunError;

/// The application id of twin recordings.
pub const APPLICATION_ID: &str = "twin";

/// The default address of a rerun viewer (`rerun` listens there).
pub const DEFAULT_VIEWER: &str = "127.0.0.1:9876";

/// How long to wait for a viewer to answer.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// How long a spawned viewer may take to start listening.
const SPAWN_TIMEOUT: Duration = Duration::from_secs(8);

/// Chunks of a fixed number of rows per entity, never by wall-clock time:
/// the same log calls make the same chunks, so a live recording and its
/// replay compare equal chunk for chunk. 64 rows are about 2 s of a 30 Hz
/// run, far less of wall-clock time for a viewer watching.
const BATCHER: ChunkBatcherConfig = ChunkBatcherConfig {
    flush_tick: Duration::MAX,
    flush_num_rows: 64,
    ..ChunkBatcherConfig::DEFAULT
};

/// The sinks of one recording (any combination).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[must_use]
pub struct Targets {
    /// Save to this `.rrd` file.
    pub rrd: Option<PathBuf>,
    /// Spawn a viewer (the `rerun` executable on `PATH`) and stream to it.
    pub spawn: bool,
    /// Stream to the viewer at this address (`host:port` or a
    /// `rerun+http://host:port/proxy` URL).
    pub connect: Option<String>,
}

impl Targets {
    /// Save to `path` only.
    pub fn rrd(path: impl Into<PathBuf>) -> Self {
        Self {
            rrd: Some(path.into()),
            ..Self::default()
        }
    }

    /// Whether there is nowhere to send a recording.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.rrd.is_none() && !self.spawn && self.connect.is_none()
    }
}

/// The recording id of a run: the same for the live recording and its
/// replay, so the two compare equal.
#[must_use]
pub fn recording_id(info: &RunInfo) -> String {
    let hash = info.scene.sha256.get(..12).unwrap_or(&info.scene.sha256);
    format!("{}-seed{}-{hash}", info.scene.name, info.seed)
}

/// A `rerun+http://host:port/proxy` URL for `addr`.
fn proxy_url(addr: &str) -> String {
    if addr.contains("://") {
        addr.to_string()
    } else {
        format!("rerun+http://{addr}/proxy")
    }
}

/// The URI of a viewer and its socket address.
fn viewer(addr: &str) -> Result<(re_uri::ProxyUri, SocketAddr), RerunError> {
    let url = proxy_url(addr);
    let bad = |why: String| RerunError::Viewer(format!("bad viewer address {addr:?}: {why}"));
    let uri = match url.parse::<re_uri::RedapUri>() {
        Ok(re_uri::RedapUri::Proxy(uri)) => uri,
        Ok(_) => return Err(bad("not a rerun+http://host:port/proxy address".into())),
        Err(e) => return Err(bad(e.to_string())),
    };
    let host = format!("{}:{}", uri.origin.format_host(), uri.origin.port);
    let socket = host
        .to_socket_addrs()
        .map_err(|e| bad(e.to_string()))?
        .next()
        .ok_or_else(|| bad("it resolves to nothing".into()))?;
    Ok((uri, socket))
}

fn listening(addr: &SocketAddr) -> bool {
    TcpStream::connect_timeout(addr, CONNECT_TIMEOUT).is_ok()
}

/// A grpc sink to a viewer that answers at `addr`, or an error saying that
/// none does (rather than a stream that waits for one forever).
fn connect(addr: &str) -> Result<GrpcSink, RerunError> {
    let (uri, socket) = viewer(addr)?;
    if !listening(&socket) {
        return Err(RerunError::Viewer(format!(
            "no rerun viewer is listening at {socket} (start one with `rerun`, or leave out --connect)"
        )));
    }
    Ok(GrpcSink::new(uri))
}

/// Spawns a viewer and returns a sink to it, or an error if none starts.
fn spawn() -> Result<GrpcSink, RerunError> {
    let opts = re_sdk::SpawnOptions::default();
    let info = re_sdk::spawn(&opts)
        .map_err(|e| RerunError::Viewer(format!("cannot spawn a rerun viewer: {e}")))?;
    let addr = format!("127.0.0.1:{}", info.port);
    let (uri, socket) = viewer(&addr)?;
    let started = std::time::Instant::now();
    while !listening(&socket) {
        if started.elapsed() > SPAWN_TIMEOUT {
            return Err(RerunError::Viewer(format!(
                "the spawned rerun viewer did not start listening on {socket} within {} s \
                 (no display? use --rrd and open the file later)",
                SPAWN_TIMEOUT.as_secs()
            )));
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    Ok(GrpcSink::new(uri))
}

/// Opens the recording of the run `info` on `targets`.
///
/// # Errors
/// The file cannot be created, or no viewer answers.
pub fn open(targets: &Targets, info: &RunInfo) -> Result<RecordingStream, RerunError> {
    let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
    if let Some(addr) = &targets.connect {
        sinks.push(Box::new(connect(addr)?));
    }
    if targets.spawn {
        sinks.push(Box::new(spawn()?));
    }
    if let Some(path) = &targets.rrd {
        let sink = FileSink::new(path.clone()).map_err(|e| RerunError::Save {
            path: path.clone(),
            message: e.to_string(),
        })?;
        sinks.push(Box::new(sink));
    }
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(recording_id(info))
        .batcher_config(BATCHER)
        .set_sinks(sinks)?;
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
    Ok(rec)
}
