//! The script's side of the link, in Rust: encodes what a script sends and
//! decodes what the twin answers. The Python package is the real client;
//! this one drives sessions in tests and benchmarks.

use std::io::{self, Read, Write};

use crate::protocol::{
    BarrierRequest, Bye, End, FromChild, Hello, Init, Obs, ObservedRobot, ProtocolError, QpRequest,
    Ready, SolveStatus, Step, Welcome, kind,
};

/// A message from the twin, decoded.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    Welcome(Welcome),
    Ready(Ready),
    Obs(Obs),
    BarrierResult {
        status: u8,
        commands: Vec<[f64; 2]>,
        solve_time_s: f64,
    },
    QpResult {
        status: u8,
        x: Vec<f64>,
    },
    Verdict(serde_json::Value),
    End(End),
    Error(String),
}

impl Reply {
    /// Whether a solve result says solved.
    #[must_use]
    pub fn solved(&self) -> bool {
        matches!(self, Reply::BarrierResult { status, .. } | Reply::QpResult { status, .. }
            if *status == SolveStatus::Solved as u8)
    }
}

/// Appends the kind byte and payload of a script's message to `out`.
pub fn encode(msg: &FromChild, out: &mut Vec<u8>) {
    let json = |out: &mut Vec<u8>, k: u8, v: serde_json::Value| {
        out.push(k);
        serde_json::to_writer(out, &v).expect("json");
    };
    let f = |out: &mut Vec<u8>, v: f64| out.extend_from_slice(&v.to_le_bytes());
    match msg {
        FromChild::Hello(h) => json(out, kind::HELLO, serde_json::to_value(h).expect("json")),
        FromChild::Init(i) => json(out, kind::INIT, serde_json::to_value(i).expect("json")),
        FromChild::Step(Step {
            iteration,
            initializing,
            commands,
        }) => {
            out.push(kind::STEP);
            out.extend_from_slice(&iteration.to_le_bytes());
            out.push(u8::from(*initializing));
            out.extend_from_slice(&(commands.len() as u32).to_le_bytes());
            for u in commands {
                f(out, u[0]);
                f(out, u[1]);
            }
        }
        FromChild::Barrier(BarrierRequest {
            walls,
            speed_set,
            safety_distance_m,
            gain,
            boundary,
            faces_mps,
            points,
            nominal,
        }) => {
            out.push(kind::BARRIER);
            out.push(u8::from(*walls) | (u8::from(*speed_set) << 1));
            f(out, *safety_distance_m);
            f(out, *gain);
            boundary.iter().chain(faces_mps).for_each(|v| f(out, *v));
            out.extend_from_slice(&(points.len() as u32).to_le_bytes());
            for p in points.iter().chain(nominal) {
                f(out, p[0]);
                f(out, p[1]);
            }
        }
        FromChild::Qp(QpRequest { n, h, f: lin, a, b }) => {
            out.push(kind::QP);
            out.push(u8::from(h.is_none()));
            out.extend_from_slice(&(*n as u32).to_le_bytes());
            out.extend_from_slice(&(b.len() as u32).to_le_bytes());
            for v in h.iter().flatten().chain(lin).chain(a).chain(b) {
                f(out, *v);
            }
        }
        FromChild::Verdict => json(out, kind::VERDICT, serde_json::json!({})),
        FromChild::Figure(fig) => {
            out.push(kind::FIGURE);
            out.extend_from_slice(&fig.iteration.to_le_bytes());
            fig.extent.iter().for_each(|v| f(out, *v));
            out.extend_from_slice(&fig.png);
        }
        FromChild::Bye(b) => json(out, kind::BYE, serde_json::to_value(b).expect("json")),
    }
}

/// Decodes one message from the twin (kind byte and payload).
pub fn decode(message: &[u8]) -> Result<Reply, ProtocolError> {
    let bad = |what: &str| ProtocolError::Malformed {
        kind: "reply",
        what: what.to_string(),
    };
    let (&k, p) = message.split_first().ok_or(ProtocolError::Empty)?;
    let json = |p: &[u8]| -> Result<serde_json::Value, ProtocolError> {
        serde_json::from_slice(p).map_err(|e| bad(&e.to_string()))
    };
    let mut at = 0usize;
    let mut num = |len: usize| -> Result<&[u8], ProtocolError> {
        let s = p.get(at..at + len).ok_or_else(|| bad("short"))?;
        at += len;
        Ok(s)
    };
    let f64_at = |s: &[u8]| f64::from_le_bytes(s.try_into().expect("8 bytes"));
    Ok(match k {
        kind::WELCOME => {
            Reply::Welcome(serde_json::from_value(json(p)?).map_err(|e| bad(&e.to_string()))?)
        }
        kind::READY => {
            Reply::Ready(serde_json::from_value(json(p)?).map_err(|e| bad(&e.to_string()))?)
        }
        kind::OBS => {
            let step = u64::from_le_bytes(num(8)?.try_into().expect("8"));
            let time_s = f64_at(num(8)?);
            let n = u32::from_le_bytes(num(4)?.try_into().expect("4")) as usize;
            let flags = num(1)?[0];
            let mut robots = Vec::with_capacity(n);
            for _ in 0..n {
                let v: Vec<f64> = (0..5)
                    .map(|_| num(8).map(f64_at))
                    .collect::<Result<_, _>>()?;
                robots.push(ObservedRobot {
                    pose: [v[0], v[1], v[2]],
                    speed: [v[3], v[4]],
                });
            }
            let distances_m = if flags & 1 != 0 {
                let mut rows = Vec::with_capacity(n);
                for _ in 0..n {
                    let mut row = [0.0; 7];
                    for v in &mut row {
                        *v = f64_at(num(8)?);
                    }
                    rows.push(row);
                }
                Some(rows)
            } else {
                None
            };
            Reply::Obs(Obs {
                step,
                time_s,
                robots,
                distances_m,
            })
        }
        kind::BARRIER_RESULT => {
            let status = num(1)?[0];
            let n = u32::from_le_bytes(num(4)?.try_into().expect("4")) as usize;
            let mut commands = Vec::with_capacity(n);
            for _ in 0..n {
                commands.push([f64_at(num(8)?), f64_at(num(8)?)]);
            }
            let solve_time_s = f64_at(num(8)?);
            Reply::BarrierResult {
                status,
                commands,
                solve_time_s,
            }
        }
        kind::QP_RESULT => {
            let status = num(1)?[0];
            let n = u32::from_le_bytes(num(4)?.try_into().expect("4")) as usize;
            let x = (0..n)
                .map(|_| num(8).map(f64_at))
                .collect::<Result<_, _>>()?;
            Reply::QpResult { status, x }
        }
        kind::VERDICT_TEXT => Reply::Verdict(json(p)?),
        kind::END => Reply::End(serde_json::from_value(json(p)?).map_err(|e| bad(&e.to_string()))?),
        kind::ERROR => Reply::Error(json(p)?["message"].as_str().unwrap_or_default().to_string()),
        other => return Err(ProtocolError::UnknownKind(other)),
    })
}

/// A Rust script: sends messages and waits for answers, over any stream.
pub struct Client<S> {
    stream: S,
    out: Vec<u8>,
    buf: Vec<u8>,
}

impl<S: Read + Write> Client<S> {
    #[must_use]
    pub fn new(stream: S) -> Self {
        Self {
            stream,
            out: Vec::new(),
            buf: Vec::new(),
        }
    }

    /// Sends one message.
    pub fn send(&mut self, msg: &FromChild) -> io::Result<()> {
        self.out.clear();
        self.out.extend_from_slice(&[0; 4]);
        encode(msg, &mut self.out);
        let len = (self.out.len() - 4) as u32;
        self.out[..4].copy_from_slice(&len.to_le_bytes());
        self.stream.write_all(&self.out)
    }

    /// Sends raw bytes (for tests of malformed input).
    pub fn send_raw(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream.write_all(bytes)
    }

    /// Waits for the next message; `Ok(None)` when the twin closed the link.
    pub fn recv(&mut self) -> Result<Option<Reply>, ProtocolError> {
        let mut len = [0u8; 4];
        match self.stream.read(&mut len[..1])? {
            0 => return Ok(None),
            _ => self.stream.read_exact(&mut len[1..])?,
        }
        let len = u32::from_le_bytes(len) as usize;
        self.buf.resize(len, 0);
        self.stream.read_exact(&mut self.buf)?;
        decode(&self.buf).map(Some)
    }

    /// Sends and waits for the answer.
    pub fn call(&mut self, msg: &FromChild) -> Result<Reply, ProtocolError> {
        self.send(msg)?;
        self.recv()?.ok_or(ProtocolError::Truncated)
    }

    /// `HELLO` for `api`, answered by `WELCOME`.
    pub fn hello(&mut self, api: &str) -> Result<Reply, ProtocolError> {
        self.call(&FromChild::Hello(Hello {
            protocol: crate::protocol::PROTOCOL_VERSION,
            api: api.to_string(),
            package: "rust-client".into(),
            python: String::new(),
        }))
    }

    /// `INIT` of robots at `poses` (no drive-in); returns `READY`'s answer
    /// and the first `OBS`.
    pub fn init(&mut self, poses: &[[f64; 3]]) -> Result<(Reply, Option<Reply>), ProtocolError> {
        let ready = self.call(&FromChild::Init(Box::new(Init {
            number_of_robots: poses.len() as i64,
            poses: poses.to_vec(),
            initial_conditions: poses.to_vec(),
            initialize: false,
            use_distance_sensors: false,
            obstacles: Vec::new(),
            show_figure: false,
            sim_in_real_time: false,
        })))?;
        if !matches!(ready, Reply::Ready(_)) {
            return Ok((ready, None));
        }
        let obs = self.recv()?;
        Ok((ready, obs))
    }

    /// `BYE` for a normal exit.
    pub fn bye(&mut self, debug_called: bool) -> io::Result<()> {
        self.send(&FromChild::Bye(Bye {
            reason: "exit".into(),
            message: String::new(),
            debug_called,
        }))
    }

    /// The stream.
    pub fn stream(&mut self) -> &mut S {
        &mut self.stream
    }
}
