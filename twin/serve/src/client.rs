//! A blocking client of the HTTP API (feature `client`), a harness that
//! starts the real `twin serve`, and the load driver the load test and the
//! load bench share.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// What the client could not do (an HTTP status is a [`Reply`], not this).
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    #[error("HTTP transport: {0}")]
    Transport(#[from] ureq::Error),
    #[error("{0}")]
    Harness(String),
}

/// An answer, whatever its status.
#[derive(Debug, Clone)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
    /// From sending the request to the end of the body.
    pub elapsed: Duration,
}

impl Reply {
    /// The body as JSON (`Null` if it is not).
    #[must_use]
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or(Value::Null)
    }

    #[must_use]
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// The first header called `name` (any case).
    #[must_use]
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// One part of a multipart form.
#[derive(Debug, Clone)]
pub enum Part {
    Text {
        name: String,
        value: String,
    },
    File {
        name: String,
        file_name: String,
        bytes: Vec<u8>,
    },
}

impl Part {
    pub fn text(name: &str, value: impl ToString) -> Self {
        Part::Text {
            name: name.into(),
            value: value.to_string(),
        }
    }

    /// A file part; `file_name` is sent as given (tests send bad ones).
    pub fn file(name: &str, file_name: &str, bytes: impl Into<Vec<u8>>) -> Self {
        Part::File {
            name: name.into(),
            file_name: file_name.into(),
            bytes: bytes.into(),
        }
    }
}

/// A `multipart/form-data` body and its content type.
#[must_use]
pub fn multipart(parts: &[Part]) -> (String, Vec<u8>) {
    let boundary = format!("twin-boundary-{}", crate::users::random_id(12));
    let mut body = Vec::new();
    for p in parts {
        body.extend_from_slice(format!("--{boundary}\r\n").as_bytes());
        match p {
            Part::Text { name, value } => {
                body.extend_from_slice(
                    format!("Content-Disposition: form-data; name=\"{name}\"\r\n\r\n{value}\r\n")
                        .as_bytes(),
                );
            }
            Part::File {
                name,
                file_name,
                bytes,
            } => {
                body.extend_from_slice(
                    format!(
                        "Content-Disposition: form-data; name=\"{name}\"; filename=\"{file_name}\"\r\nContent-Type: application/octet-stream\r\n\r\n"
                    )
                    .as_bytes(),
                );
                body.extend_from_slice(bytes);
                body.extend_from_slice(b"\r\n");
            }
        }
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// A client of one server, with or without a token.
#[derive(Clone)]
pub struct Client {
    pub base: String,
    pub token: Option<String>,
    agent: ureq::Agent,
}

impl Client {
    /// `base` is `http://host:port`.
    #[must_use]
    pub fn new(base: &str, token: Option<&str>) -> Self {
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(120)))
            .build()
            .into();
        Self {
            base: base.trim_end_matches('/').to_string(),
            token: token.map(str::to_string),
            agent,
        }
    }

    fn finish(
        started: Instant,
        r: Result<ureq::http::Response<ureq::Body>, ureq::Error>,
    ) -> Result<Reply, ClientError> {
        let mut r = r?;
        let headers = r
            .headers()
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_str().unwrap_or("").to_string()))
            .collect();
        let status = r.status().as_u16();
        let body = r.body_mut().with_config().limit(u64::MAX).read_to_vec()?;
        Ok(Reply {
            status,
            headers,
            body,
            elapsed: started.elapsed(),
        })
    }

    fn auth<B>(
        &self,
        mut req: ureq::RequestBuilder<B>,
        extra: &[(&str, &str)],
    ) -> ureq::RequestBuilder<B> {
        if let Some(t) = &self.token {
            req = req.header("Authorization", format!("Bearer {t}"));
        }
        for (k, v) in extra {
            req = req.header(*k, *v);
        }
        req
    }

    /// `GET path` with extra headers.
    pub fn get_with(&self, path: &str, headers: &[(&str, &str)]) -> Result<Reply, ClientError> {
        let t = Instant::now();
        let req = self.auth(self.agent.get(format!("{}{path}", self.base)), headers);
        Self::finish(t, req.call())
    }

    pub fn get(&self, path: &str) -> Result<Reply, ClientError> {
        self.get_with(path, &[])
    }

    /// `POST path` with a JSON body (`Null`: none) and extra headers.
    pub fn post_json(
        &self,
        path: &str,
        body: &Value,
        headers: &[(&str, &str)],
    ) -> Result<Reply, ClientError> {
        let t = Instant::now();
        let req = self.auth(self.agent.post(format!("{}{path}", self.base)), headers);
        let r = if body.is_null() {
            req.send_empty()
        } else {
            req.header("Content-Type", "application/json")
                .send(body.to_string().as_bytes())
        };
        Self::finish(t, r)
    }

    /// `POST path` with a multipart form.
    pub fn post_form(
        &self,
        path: &str,
        parts: &[Part],
        headers: &[(&str, &str)],
    ) -> Result<Reply, ClientError> {
        let (ct, body) = multipart(parts);
        let t = Instant::now();
        let req = self.auth(self.agent.post(format!("{}{path}", self.base)), headers);
        Self::finish(t, req.header("Content-Type", ct).send(&body[..]))
    }

    /// Submits an experiment (`POST /api/experiments`).
    pub fn submit(&self, parts: &[Part]) -> Result<Reply, ClientError> {
        self.post_form("/api/experiments", parts, &[])
    }

    /// Polls `GET /api/experiments/{id}` until a final state or `timeout`;
    /// returns the last answer's JSON.
    pub fn wait_final(&self, id: &str, timeout: Duration) -> Result<Value, ClientError> {
        let t = Instant::now();
        loop {
            let r = self.get(&format!("/api/experiments/{id}"))?;
            let v = r.json();
            let state = v["state"].as_str().unwrap_or("");
            if matches!(state, "done" | "failed" | "rejected" | "cancelled") {
                return Ok(v);
            }
            if t.elapsed() > timeout {
                return Err(ClientError::Harness(format!(
                    "experiment {id} still {state} after {timeout:?}: {}",
                    r.text()
                )));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

/// A `twin serve` process started for a test or a bench.
pub struct ServerProcess {
    child: Option<Child>,
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    /// What it printed before `listening on ...`.
    pub banner: Vec<String>,
}

impl ServerProcess {
    /// Starts `twin serve --config <config>` (which should listen on
    /// `127.0.0.1:0`) and waits for its address. Its stderr goes to
    /// `<config's folder>/server.log` (appended).
    pub fn start(
        twin_bin: &Path,
        config: &Path,
        env: &[(&str, &std::ffi::OsStr)],
    ) -> Result<Self, ClientError> {
        let log_path = config.with_file_name("server.log");
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(|e| ClientError::Harness(format!("{}: {e}", log_path.display())))?;
        let mut cmd = Command::new(twin_bin);
        cmd.args(["serve", "--config"]).arg(config);
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .map_err(|e| {
                ClientError::Harness(format!("cannot start {}: {e}", twin_bin.display()))
            })?;
        let stdout = child.stdout.take().expect("piped");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut banner = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(line) => {
                    if let Some(url) = line.strip_prefix("listening on ") {
                        // Keep reading its stdout so it never blocks on a full pipe.
                        std::thread::spawn(move || while rx.recv().is_ok() {});
                        return Ok(Self {
                            child: Some(child),
                            url: url.trim().to_string(),
                            banner,
                        });
                    }
                    banner.push(line);
                }
                Err(_) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
                    return Err(ClientError::Harness(format!(
                        "twin serve did not start; it printed {banner:?}; its log:\n{log}"
                    )));
                }
            }
        }
    }

    #[must_use]
    pub fn client(&self, token: Option<&str>) -> Client {
        Client::new(&self.url, token)
    }

    /// The server's process id.
    #[must_use]
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// SIGKILL, no chance to clean up.
    pub fn kill9(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// SIGTERM and waits for it to exit; returns its exit code.
    pub fn stop(&mut self) -> Option<i32> {
        let mut c = self.child.take()?;
        // SAFETY: signalling our own child.
        unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        c.wait().ok().and_then(|s| s.code())
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// Runs `twin serve user add NAME [--admin] --config CONFIG` and returns
/// the token it printed.
pub fn add_user(
    twin_bin: &Path,
    config: &Path,
    name: &str,
    admin: bool,
) -> Result<String, ClientError> {
    let mut cmd = Command::new(twin_bin);
    cmd.args(["serve", "--config"])
        .arg(config)
        .args(["user", "add", name]);
    if admin {
        cmd.arg("--admin");
    }
    let out = cmd
        .output()
        .map_err(|e| ClientError::Harness(format!("cannot run {}: {e}", twin_bin.display())))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace()
        .find(|w| w.starts_with("twin_"))
        .map(str::to_string)
        .ok_or_else(|| {
            ClientError::Harness(format!(
                "twin serve user add {name} printed no token: {text}{}",
                String::from_utf8_lossy(&out.stderr)
            ))
        })
}

/// The `twin` binary next to this executable's profile folder
/// (`target/release/twin` for `target/release/deps/<test>`).
#[must_use]
pub fn twin_bin_beside(exe: &Path) -> PathBuf {
    let profile = exe
        .parent()
        .and_then(Path::parent)
        .expect("a target folder layout");
    profile.join("twin")
}

/// How the load driver loads.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    pub submissions: usize,
    pub clients: usize,
    /// The form every submission sends.
    pub parts: Vec<Part>,
    /// Between two polls of one client.
    pub poll_interval: Duration,
    /// Give up waiting for the final states after this.
    pub timeout: Duration,
}

/// One request of the load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    Submit,
    Get,
    List,
}

/// What the load did.
#[derive(Debug, Default)]
pub struct LoadReport {
    /// Ids the server gave, in the order the answers came.
    pub ids: Vec<String>,
    /// Final state of each id (as last read).
    pub states: std::collections::BTreeMap<String, String>,
    /// Every request's kind, status and latency.
    pub requests: Vec<(Op, u16, Duration)>,
    pub errors: Vec<String>,
    pub wall: Duration,
}

impl LoadReport {
    /// The `q` quantile (0..=1) of the latencies of `op` (all when `None`).
    #[must_use]
    pub fn quantile(&self, op: Option<Op>, q: f64) -> Option<Duration> {
        let mut v: Vec<Duration> = self
            .requests
            .iter()
            .filter(|(o, _, _)| op.is_none_or(|x| x == *o))
            .map(|r| r.2)
            .collect();
        if v.is_empty() {
            return None;
        }
        v.sort();
        let i = ((v.len() as f64 - 1.0) * q).round() as usize;
        Some(v[i.min(v.len() - 1)])
    }

    #[must_use]
    pub fn count(&self, op: Option<Op>) -> usize {
        self.requests
            .iter()
            .filter(|(o, _, _)| op.is_none_or(|x| x == *o))
            .count()
    }
}

/// `clients` threads (client `i` with `tokens[i % len]`) submit
/// `submissions` experiments between them, then poll each of theirs (and
/// their list) until all are final.
#[must_use]
pub fn load(url: &str, tokens: &[String], o: &LoadOptions) -> LoadReport {
    let started = Instant::now();
    let results: Vec<LoadReport> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..o.clients)
            .map(|i| {
                let token = tokens[i % tokens.len()].clone();
                let n = o.submissions / o.clients + usize::from(i < o.submissions % o.clients);
                s.spawn(move || one_client(&Client::new(url, Some(&token)), n, o))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("client thread"))
            .collect()
    });
    let mut all = LoadReport::default();
    for r in results {
        all.ids.extend(r.ids);
        all.states.extend(r.states);
        all.requests.extend(r.requests);
        all.errors.extend(r.errors);
    }
    all.wall = started.elapsed();
    all
}

fn one_client(c: &Client, n: usize, o: &LoadOptions) -> LoadReport {
    let mut r = LoadReport::default();
    for _ in 0..n {
        match c.submit(&o.parts) {
            Ok(reply) => {
                r.requests.push((Op::Submit, reply.status, reply.elapsed));
                match reply.json()["id"].as_str() {
                    Some(id) if reply.status == 201 => r.ids.push(id.to_string()),
                    _ => r
                        .errors
                        .push(format!("submit: {} {}", reply.status, reply.text())),
                }
            }
            Err(e) => r.errors.push(format!("submit: {e}")),
        }
    }
    let mut open: Vec<String> = r.ids.clone();
    let deadline = Instant::now() + o.timeout;
    while !open.is_empty() && Instant::now() < deadline {
        std::thread::sleep(o.poll_interval);
        match c.get("/api/experiments?limit=1000") {
            Ok(reply) => r.requests.push((Op::List, reply.status, reply.elapsed)),
            Err(e) => r.errors.push(format!("list: {e}")),
        }
        let mut still = Vec::new();
        for id in open {
            match c.get(&format!("/api/experiments/{id}")) {
                Ok(reply) => {
                    r.requests.push((Op::Get, reply.status, reply.elapsed));
                    let state = reply.json()["state"].as_str().unwrap_or("?").to_string();
                    let fin =
                        matches!(state.as_str(), "done" | "failed" | "rejected" | "cancelled");
                    r.states.insert(id.clone(), state);
                    if !fin {
                        still.push(id);
                    }
                }
                Err(e) => {
                    r.errors.push(format!("get {id}: {e}"));
                    still.push(id);
                }
            }
        }
        open = still;
    }
    for id in open {
        r.errors
            .push(format!("{id} not final after {:?}", o.timeout));
    }
    r
}
