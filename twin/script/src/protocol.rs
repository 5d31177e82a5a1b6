//! The script link's wire format (`docs/script-link.md`): length-prefixed
//! messages, binary for the per-step ones, JSON for the rare ones.
//!
//! Decoding never panics: a short, long, unknown or malformed message is a
//! [`ProtocolError`] that names what was wrong.

use std::io::{self, Read, Write};

use serde::{Deserialize, Serialize};
use twin_core::RobotId;

/// Version of the protocol both sides speak.
pub const PROTOCOL_VERSION: u32 = 1;

/// Largest message accepted (bytes after the length field).
pub const MAX_MESSAGE_BYTES: usize = 64 << 20;

/// Message kinds, child to twin.
pub mod kind {
    pub const HELLO: u8 = 0x01;
    pub const INIT: u8 = 0x02;
    pub const STEP: u8 = 0x03;
    pub const BARRIER: u8 = 0x04;
    pub const QP: u8 = 0x05;
    pub const VERDICT: u8 = 0x06;
    pub const FIGURE: u8 = 0x07;
    pub const BYE: u8 = 0x08;
    // Twin to child.
    pub const WELCOME: u8 = 0x81;
    pub const READY: u8 = 0x82;
    pub const OBS: u8 = 0x83;
    pub const BARRIER_RESULT: u8 = 0x84;
    pub const QP_RESULT: u8 = 0x85;
    pub const VERDICT_TEXT: u8 = 0x86;
    pub const END: u8 = 0x8e;
    pub const ERROR: u8 = 0x8f;
}

/// Why a message could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("the link failed: {0}")]
    Io(#[from] io::Error),
    #[error("a message of {0} bytes is longer than the limit of {MAX_MESSAGE_BYTES} bytes")]
    TooLong(usize),
    #[error("an empty message (no kind byte)")]
    Empty,
    #[error("unknown message kind 0x{0:02x}")]
    UnknownKind(u8),
    #[error("message {kind}: {what}")]
    Malformed { kind: &'static str, what: String },
    #[error("the link closed in the middle of a message")]
    Truncated,
}

/// `HELLO`: the package introduces itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    pub protocol: u32,
    pub api: String,
    #[serde(default)]
    pub package: String,
    #[serde(default)]
    pub python: String,
}

/// `INIT`: `Robotarium(...)` was constructed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Init {
    pub number_of_robots: i64,
    /// Where the robots start `[x, y, theta]`.
    pub poses: Vec<[f64; 3]>,
    /// The script's initial conditions (the V2 drive-in phase's goals).
    #[serde(default)]
    pub initial_conditions: Vec<[f64; 3]>,
    /// A V2 drive-in phase follows.
    #[serde(default)]
    pub initialize: bool,
    #[serde(default)]
    pub use_distance_sensors: bool,
    /// Line-segment obstacles `[[x1, y1], [x2, y2]]`.
    #[serde(default)]
    pub obstacles: Vec<[[f64; 2]; 2]>,
    #[serde(default)]
    pub show_figure: bool,
    #[serde(default)]
    pub sim_in_real_time: bool,
}

/// `STEP`: the script called `step()`.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// 1-based count of `step()` calls.
    pub iteration: u64,
    /// A step of the V2 drive-in phase (not checked).
    pub initializing: bool,
    /// `[v_mps, omega_radps]` per robot.
    pub commands: Vec<[f64; 2]>,
}

/// `BARRIER`: one single-integrator barrier QP in rps form.
#[derive(Debug, Clone, PartialEq)]
pub struct BarrierRequest {
    pub walls: bool,
    pub speed_set: bool,
    pub safety_distance_m: f64,
    pub gain: f64,
    pub boundary: [f64; 4],
    /// Offsets `b_k` of the octagon faces `cos(k pi/4) u_x + sin(k pi/4) u_y <= b_k`.
    pub faces_mps: [f64; 8],
    pub points: Vec<[f64; 2]>,
    pub nominal: Vec<[f64; 2]>,
}

/// `QP`: `min 1/2 x^T H x + f^T x` subject to `A x <= b`.
#[derive(Debug, Clone, PartialEq)]
pub struct QpRequest {
    pub n: usize,
    /// Row-major `n x n`; `None`: the identity.
    pub h: Option<Vec<f64>>,
    pub f: Vec<f64>,
    /// Row-major `m x n`.
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// `FIGURE`: the script's figure as an image of the arena.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub iteration: u64,
    /// `[x_min, x_max, y_min, y_max]` (m) the image covers.
    pub extent: [f64; 4],
    pub png: Vec<u8>,
}

/// `BYE`: the interpreter is exiting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bye {
    pub reason: String,
    #[serde(default)]
    pub message: String,
    #[serde(default)]
    pub debug_called: bool,
}

/// A message from the script.
#[derive(Debug, Clone, PartialEq)]
pub enum FromChild {
    Hello(Hello),
    Init(Box<Init>),
    Step(Step),
    Barrier(BarrierRequest),
    Qp(QpRequest),
    Verdict,
    Figure(Figure),
    Bye(Bye),
}

impl FromChild {
    /// The message's name, as in the protocol document.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            FromChild::Hello(_) => "HELLO",
            FromChild::Init(_) => "INIT",
            FromChild::Step(_) => "STEP",
            FromChild::Barrier(_) => "BARRIER",
            FromChild::Qp(_) => "QP",
            FromChild::Verdict => "VERDICT",
            FromChild::Figure(_) => "FIGURE",
            FromChild::Bye(_) => "BYE",
        }
    }
}

/// `WELCOME`: the twin's answer to `HELLO`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Welcome {
    pub protocol: u32,
    pub api: String,
    pub twin: String,
    pub dt_s: f64,
    pub seed: u64,
    pub boundaries: [f64; 4],
    pub max_robots: usize,
    pub declared_robots: Option<usize>,
    pub iteration_cap: Option<u64>,
}

/// `READY`: the robots are placed; an `OBS` follows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ready {
    pub number_of_robots: usize,
    pub robot_ids: Vec<RobotId>,
}

/// One robot in an `OBS`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservedRobot {
    /// The camera's view `[x_m, y_m, theta_rad]`.
    pub pose: [f64; 3],
    /// True forward speed (m/s) and angular speed (rad/s).
    pub speed: [f64; 2],
}

/// `OBS`: what the script sees at the start of a step.
#[derive(Debug, Clone, PartialEq)]
pub struct Obs {
    pub step: u64,
    pub time_s: f64,
    pub robots: Vec<ObservedRobot>,
    /// Seven readings per robot (m, -1 for none), when the sensors are on.
    pub distances_m: Option<Vec<[f64; 7]>>,
}

/// Outcome of a `BARRIER` or `QP` solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum SolveStatus {
    Solved = 0,
    Infeasible = 1,
    Failed = 2,
    Invalid = 3,
}

/// `END`: the twin ended the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct End {
    pub reason: String,
    pub message: String,
}

/// A message to the script.
#[derive(Debug, Clone, PartialEq)]
pub enum ToChild {
    Welcome(Welcome),
    Ready(Ready),
    Obs(Obs),
    BarrierResult {
        status: SolveStatus,
        commands: Vec<[f64; 2]>,
        solve_time_s: f64,
    },
    QpResult {
        status: SolveStatus,
        x: Vec<f64>,
    },
    Verdict(serde_json::Value),
    End(End),
    Error(String),
}

/// Reads one message; `Ok(None)` when the link closed between messages.
pub fn read_message(
    r: &mut impl Read,
    buf: &mut Vec<u8>,
) -> Result<Option<FromChild>, ProtocolError> {
    let mut len = [0u8; 4];
    match read_full(r, &mut len)? {
        0 => return Ok(None),
        4 => {}
        _ => return Err(ProtocolError::Truncated),
    }
    let len = u32::from_le_bytes(len) as usize;
    if len > MAX_MESSAGE_BYTES {
        return Err(ProtocolError::TooLong(len));
    }
    if len == 0 {
        return Err(ProtocolError::Empty);
    }
    buf.resize(len, 0);
    if read_full(r, buf)? != len {
        return Err(ProtocolError::Truncated);
    }
    decode(buf).map(Some)
}

/// Reads messages off a stream that may time out between (or inside)
/// messages: bytes are kept until a whole message is in.
#[derive(Debug, Default)]
pub struct FrameReader {
    buf: Vec<u8>,
    /// Bytes of `buf` that hold data.
    filled: usize,
}

/// What [`FrameReader::poll`] found.
#[derive(Debug)]
pub enum Polled {
    Message(FromChild),
    /// Nothing whole yet (the read timed out).
    Pending,
    /// The peer closed the link between messages.
    Closed,
}

impl FrameReader {
    /// The next message, if one is whole after at most one read.
    pub fn poll(&mut self, r: &mut impl Read) -> Result<Polled, ProtocolError> {
        loop {
            if let Some(msg) = self.take()? {
                return Ok(Polled::Message(msg));
            }
            if self.buf.len() - self.filled < 64 * 1024 {
                self.buf.resize(self.filled + 64 * 1024, 0);
            }
            match r.read(&mut self.buf[self.filled..]) {
                Ok(0) if self.filled == 0 => return Ok(Polled::Closed),
                Ok(0) => return Err(ProtocolError::Truncated),
                Ok(k) => self.filled += k,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(Polled::Pending);
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// Decodes the first whole message in the buffer, if any.
    fn take(&mut self) -> Result<Option<FromChild>, ProtocolError> {
        if self.filled < 4 {
            return Ok(None);
        }
        let len = u32::from_le_bytes(self.buf[..4].try_into().expect("4 bytes")) as usize;
        if len > MAX_MESSAGE_BYTES {
            return Err(ProtocolError::TooLong(len));
        }
        if len == 0 {
            return Err(ProtocolError::Empty);
        }
        if self.filled < 4 + len {
            if self.buf.len() < 4 + len {
                self.buf.resize(4 + len, 0);
            }
            return Ok(None);
        }
        let msg = decode(&self.buf[4..4 + len]);
        self.buf.copy_within(4 + len..self.filled, 0);
        self.filled -= 4 + len;
        msg.map(Some)
    }
}

/// Reads until `buf` is full or the stream ends; the bytes read.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Decodes one message (kind byte and payload).
pub fn decode(message: &[u8]) -> Result<FromChild, ProtocolError> {
    let (&k, payload) = message.split_first().ok_or(ProtocolError::Empty)?;
    match k {
        kind::HELLO => Ok(FromChild::Hello(json(payload, "HELLO")?)),
        kind::INIT => Ok(FromChild::Init(Box::new(json(payload, "INIT")?))),
        kind::STEP => decode_step(payload),
        kind::BARRIER => decode_barrier(payload),
        kind::QP => decode_qp(payload),
        kind::VERDICT => Ok(FromChild::Verdict),
        kind::FIGURE => {
            let mut c = Cursor::new(payload, "FIGURE");
            let iteration = c.u64()?;
            let extent = c.f64s::<4>()?;
            Ok(FromChild::Figure(Figure {
                iteration,
                extent,
                png: c.rest().to_vec(),
            }))
        }
        kind::BYE => Ok(FromChild::Bye(json(payload, "BYE")?)),
        other => Err(ProtocolError::UnknownKind(other)),
    }
}

fn json<T: for<'de> Deserialize<'de>>(
    payload: &[u8],
    kind: &'static str,
) -> Result<T, ProtocolError> {
    serde_json::from_slice(payload).map_err(|e| ProtocolError::Malformed {
        kind,
        what: format!("bad JSON: {e}"),
    })
}

fn decode_step(payload: &[u8]) -> Result<FromChild, ProtocolError> {
    let mut c = Cursor::new(payload, "STEP");
    let iteration = c.u64()?;
    let flags = c.u8()?;
    let n = c.count(16)?;
    let commands = (0..n).map(|_| c.f64s::<2>()).collect::<Result<_, _>>()?;
    c.end()?;
    Ok(FromChild::Step(Step {
        iteration,
        initializing: flags & 1 != 0,
        commands,
    }))
}

fn decode_barrier(payload: &[u8]) -> Result<FromChild, ProtocolError> {
    let mut c = Cursor::new(payload, "BARRIER");
    let flags = c.u8()?;
    let safety_distance_m = c.f64()?;
    let gain = c.f64()?;
    let boundary = c.f64s::<4>()?;
    let faces_mps = c.f64s::<8>()?;
    let n = c.count(32)?;
    let points = (0..n).map(|_| c.f64s::<2>()).collect::<Result<_, _>>()?;
    let nominal = (0..n).map(|_| c.f64s::<2>()).collect::<Result<_, _>>()?;
    c.end()?;
    Ok(FromChild::Barrier(BarrierRequest {
        walls: flags & 1 != 0,
        speed_set: flags & 2 != 0,
        safety_distance_m,
        gain,
        boundary,
        faces_mps,
        points,
        nominal,
    }))
}

fn decode_qp(payload: &[u8]) -> Result<FromChild, ProtocolError> {
    let mut c = Cursor::new(payload, "QP");
    let flags = c.u8()?;
    let n = c.u32()? as usize;
    let m = c.u32()? as usize;
    let identity = flags & 1 != 0;
    let want = (if identity { 0 } else { n * n }) + n + m * n + m;
    if c.remaining() != want.saturating_mul(8) {
        return Err(c.error(format!(
            "{} bytes for n = {n}, m = {m}, expected {}",
            c.remaining(),
            want.saturating_mul(8)
        )));
    }
    let h = if identity {
        None
    } else {
        Some(c.f64_vec(n * n)?)
    };
    let f = c.f64_vec(n)?;
    let a = c.f64_vec(m * n)?;
    let b = c.f64_vec(m)?;
    Ok(FromChild::Qp(QpRequest { n, h, f, a, b }))
}

/// Reads little-endian numbers off a payload.
struct Cursor<'a> {
    bytes: &'a [u8],
    kind: &'static str,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8], kind: &'static str) -> Self {
        Self { bytes, kind }
    }
    fn error(&self, what: String) -> ProtocolError {
        ProtocolError::Malformed {
            kind: self.kind,
            what,
        }
    }
    fn take<const N: usize>(&mut self) -> Result<[u8; N], ProtocolError> {
        if self.bytes.len() < N {
            return Err(self.error(format!(
                "ends early ({} bytes left, {N} needed)",
                self.bytes.len()
            )));
        }
        let (head, tail) = self.bytes.split_at(N);
        self.bytes = tail;
        Ok(head.try_into().expect("split at N"))
    }
    fn u8(&mut self) -> Result<u8, ProtocolError> {
        Ok(self.take::<1>()?[0])
    }
    fn u32(&mut self) -> Result<u32, ProtocolError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn u64(&mut self) -> Result<u64, ProtocolError> {
        Ok(u64::from_le_bytes(self.take()?))
    }
    fn f64(&mut self) -> Result<f64, ProtocolError> {
        Ok(f64::from_le_bytes(self.take()?))
    }
    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], ProtocolError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }
    fn f64_vec(&mut self, n: usize) -> Result<Vec<f64>, ProtocolError> {
        (0..n).map(|_| self.f64()).collect()
    }
    /// A `u32` count of items of `item_bytes` each, checked against what is left.
    fn count(&mut self, item_bytes: usize) -> Result<usize, ProtocolError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(item_bytes) > self.bytes.len() {
            return Err(self.error(format!(
                "says {n} items but has only {} bytes left",
                self.bytes.len()
            )));
        }
        Ok(n)
    }
    fn remaining(&self) -> usize {
        self.bytes.len()
    }
    fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.bytes)
    }
    fn end(&self) -> Result<(), ProtocolError> {
        if self.bytes.is_empty() {
            Ok(())
        } else {
            Err(self.error(format!("{} bytes too many", self.bytes.len())))
        }
    }
}

/// Writes one message to the script.
pub fn write_message(w: &mut impl Write, msg: &ToChild, buf: &mut Vec<u8>) -> io::Result<()> {
    buf.clear();
    buf.extend_from_slice(&[0; 4]);
    encode(msg, buf);
    let len = u32::try_from(buf.len() - 4).expect("messages stay below 4 GiB");
    buf[..4].copy_from_slice(&len.to_le_bytes());
    w.write_all(buf)
}

/// Appends the kind byte and payload of `msg` to `out`.
pub fn encode(msg: &ToChild, out: &mut Vec<u8>) {
    let put_json = |out: &mut Vec<u8>, k: u8, v: &dyn erased::Json| {
        out.push(k);
        v.write(out);
    };
    match msg {
        ToChild::Welcome(w) => put_json(out, kind::WELCOME, w),
        ToChild::Ready(r) => put_json(out, kind::READY, r),
        ToChild::Obs(o) => {
            out.push(kind::OBS);
            out.extend_from_slice(&o.step.to_le_bytes());
            out.extend_from_slice(&o.time_s.to_le_bytes());
            put_u32(out, o.robots.len());
            out.push(u8::from(o.distances_m.is_some()));
            for r in &o.robots {
                for v in r.pose.iter().chain(&r.speed) {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
            for row in o.distances_m.iter().flatten() {
                for v in row {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        ToChild::BarrierResult {
            status,
            commands,
            solve_time_s,
        } => {
            out.push(kind::BARRIER_RESULT);
            out.push(*status as u8);
            put_u32(out, commands.len());
            for u in commands {
                out.extend_from_slice(&u[0].to_le_bytes());
                out.extend_from_slice(&u[1].to_le_bytes());
            }
            out.extend_from_slice(&solve_time_s.to_le_bytes());
        }
        ToChild::QpResult { status, x } => {
            out.push(kind::QP_RESULT);
            out.push(*status as u8);
            put_u32(out, x.len());
            for v in x {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        ToChild::Verdict(v) => put_json(out, kind::VERDICT_TEXT, v),
        ToChild::End(e) => put_json(out, kind::END, e),
        ToChild::Error(message) => {
            put_json(out, kind::ERROR, &serde_json::json!({ "message": message }));
        }
    }
}

fn put_u32(out: &mut Vec<u8>, n: usize) {
    out.extend_from_slice(&u32::try_from(n).expect("counts fit u32").to_le_bytes());
}

/// JSON payloads of any serializable type, behind one object-safe trait.
mod erased {
    pub trait Json {
        fn write(&self, out: &mut Vec<u8>);
    }
    impl<T: serde::Serialize> Json for T {
        fn write(&self, out: &mut Vec<u8>) {
            serde_json::to_writer(out, self).expect("plain data serializes");
        }
    }
}

#[cfg(test)]
mod tests;
