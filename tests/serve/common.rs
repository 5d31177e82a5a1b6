//! Shared by the `twin serve` end-to-end tests: a real `twin serve` on
//! 127.0.0.1:0 with a real SQLite file in a scratch folder, its users, and
//! the experiments the tests submit.

#![allow(dead_code, unused_imports)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use serde_json::Value;
pub use twin_serve::client::{Client, Part, Reply, ServerProcess};
use twin_tests::{python, root, scratch, twin_bin};

/// A running service with three users: alice and bob (users), root (admin).
pub struct TestServer {
    pub dir: PathBuf,
    pub config: PathBuf,
    pub process: ServerProcess,
    pub alice: String,
    pub bob: String,
    pub root: String,
    /// More environment of the server process (kept for restarts).
    pub env: Vec<(String, std::ffi::OsString)>,
}

/// Mesa wants a private runtime dir (the video is rendered with lavapipe).
pub fn runtime_dir() -> PathBuf {
    let d = std::env::var_os("XDG_RUNTIME_DIR").map_or_else(
        || std::env::temp_dir().join(format!("twin-serve-xdg-{}", std::process::id())),
        PathBuf::from,
    );
    std::fs::create_dir_all(&d).unwrap();
    let _ = std::fs::set_permissions(&d, std::os::unix::fs::PermissionsExt::from_mode(0o700));
    d
}

/// The settings every test server has, then `extra` (TOML keys; a
/// `[limits]` table must come last).
pub fn config_text(extra: &str) -> String {
    format!(
        "listen = \"127.0.0.1:0\"\ndata_dir = \"data\"\npython = {:?}\nverification_runs = 2\nverification_jobs = 2\n{extra}\n",
        python().display().to_string()
    )
}

impl TestServer {
    /// Writes the config in a fresh scratch folder `name`, adds the users
    /// and starts the server.
    pub fn start(name: &str, extra: &str) -> Self {
        Self::start_with_env(name, extra, Vec::new())
    }

    /// [`Self::start`], the server with more environment (`SLURM_CONF`).
    pub fn start_with_env(name: &str, extra: &str, env: Vec<(String, std::ffi::OsString)>) -> Self {
        let dir = scratch(name);
        let config = dir.join("serve.toml");
        std::fs::write(&config, config_text(extra)).unwrap();
        let add = |n: &str, admin: bool| {
            twin_serve::client::add_user(&twin_bin(), &config, n, admin).unwrap()
        };
        let (alice, bob, root) = (add("alice", false), add("bob", false), add("root", true));
        let process = Self::spawn(&config, &env);
        Self {
            dir,
            config,
            process,
            alice,
            bob,
            root,
            env,
        }
    }

    fn spawn(config: &Path, env: &[(String, std::ffi::OsString)]) -> ServerProcess {
        let xdg = runtime_dir();
        let mut all: Vec<(&str, &std::ffi::OsStr)> = vec![("XDG_RUNTIME_DIR", xdg.as_os_str())];
        all.extend(env.iter().map(|(k, v)| (k.as_str(), v.as_os_str())));
        ServerProcess::start(&twin_bin(), config, &all).unwrap()
    }

    /// Starts the server again on the same data (after a stop or a kill).
    pub fn restart(&mut self) {
        self.process = Self::spawn(&self.config, &self.env);
    }

    pub fn data(&self) -> PathBuf {
        self.dir.join("data")
    }

    pub fn client(&self, token: &str) -> Client {
        self.process.client(Some(token))
    }

    pub fn anonymous(&self) -> Client {
        self.process.client(None)
    }

    /// What the server wrote on stderr.
    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("server.log")).unwrap_or_default()
    }
}

/// A test script of tests/scripts.
pub fn script(name: &str) -> Vec<u8> {
    std::fs::read(root().join("tests/scripts").join(name)).unwrap()
}

/// A scene of `robots` robots on a line driving to the line above, for
/// `duration_s`; `barriers` is its `[safety] enabled`.
pub fn tiny_scene(robots: usize, duration_s: f64, barriers: bool) -> String {
    let mut s = format!("name = \"tiny\"\nduration_s = {duration_s:?}\nseed = 3\n\n");
    let mut goals = Vec::new();
    for i in 0..robots {
        let x = -0.6 + 0.4 * i as f64;
        s += &format!("[[robots]]\nid = {i}\npose = [{x:.2}, -0.3, 1.5708]\n\n");
        goals.push(format!("[{x:.2}, 0.3, 1.5708]"));
    }
    s += &format!(
        "[controller.go_to_pose]\ngoals = [{}]\nmax_speed_mps = 0.15\n\n[safety]\nenabled = {barriers}\n",
        goals.join(", ")
    );
    s
}

/// The form of a script submission.
pub fn script_form(
    file_name: &str,
    source: &[u8],
    robots: usize,
    duration_s: f64,
    extra: &[Part],
) -> Vec<Part> {
    let mut parts = vec![
        Part::file("script", file_name, source.to_vec()),
        Part::text("robots", robots),
        Part::text("duration_s", duration_s),
    ];
    parts.extend_from_slice(extra);
    parts
}

pub fn scene_form(text: &str) -> Vec<Part> {
    vec![Part::file("scene", "tiny.toml", text.as_bytes().to_vec())]
}

/// Submits and returns the new experiment's id (201 expected).
pub fn submit(c: &Client, parts: &[Part]) -> String {
    let r = c.submit(parts).unwrap();
    assert_eq!(r.status, 201, "{}", r.text());
    r.json()["id"].as_str().unwrap().to_string()
}

/// Waits for a final state (at most `secs`).
pub fn wait_final(s: &TestServer, c: &Client, id: &str, secs: u64) -> Value {
    c.wait_final(id, Duration::from_secs(secs))
        .unwrap_or_else(|e| panic!("{e}\nserver log:\n{}", s.log()))
}

/// Waits until `id` is in `state` (at most `secs`).
pub fn wait_state(c: &Client, id: &str, state: &str, secs: u64) -> Value {
    let t = std::time::Instant::now();
    loop {
        let v = c.get(&format!("/api/experiments/{id}")).unwrap().json();
        if v["state"] == state {
            return v;
        }
        assert!(
            t.elapsed() < Duration::from_secs(secs),
            "{id} never {state}: {v}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The states an experiment went through.
pub fn path(v: &Value) -> Vec<String> {
    v["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["to"].as_str().unwrap().to_string())
        .collect()
}

/// Every file under `dir`, relative, sorted.
pub fn tree(dir: &Path) -> Vec<String> {
    fn walk(d: &Path, base: &Path, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, base, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Runs the venv's Python with `args`; returns stdout (fails on an error).
pub fn py(args: &[&std::ffi::OsStr]) -> String {
    let o = Command::new(python()).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "python {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `PRAGMA integrity_check` by Python's own sqlite3 module.
pub fn integrity_check(db: &Path) -> String {
    py(&[
        "-c".as_ref(),
        "import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); print(c.execute('pragma integrity_check').fetchone()[0])".as_ref(),
        db.as_os_str(),
    ])
    .trim()
    .to_string()
}
