//! Helpers shared by the end-to-end tests: where the workspace, the `twin`
//! binary and the independent readers (Python venv) are.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The workspace root: from `CARGO_MANIFEST_DIR` as cargo sets it when it
/// runs the tests (a build reused from another checkout of the same target
/// folder must not read that checkout's files), else as it was at build time.
#[must_use]
pub fn root() -> PathBuf {
    let manifest = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from);
    manifest
        .parent()
        .expect("tests/ is in the workspace")
        .to_path_buf()
}

/// The `twin` binary of this build profile, built on first use if
/// `cargo test` was run without it (e.g. `-p twin-tests` alone).
#[must_use]
pub fn twin_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        // A binary built already (by `cargo build -p twin -p twin-tests`,
        // whose features differ from `-p twin` alone): no rebuild.
        if let Some(bin) = std::env::var_os("TWIN_TEST_BIN").map(PathBuf::from) {
            assert!(
                bin.exists(),
                "TWIN_TEST_BIN: no binary at {}",
                bin.display()
            );
            return bin;
        }
        // current_exe is <target>/<profile>/deps/<test>-<hash>
        let exe = std::env::current_exe().expect("test executable path");
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target layout")
            .to_path_buf();
        let bin = profile_dir.join("twin");
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let status = Command::new(env!("CARGO"))
            .current_dir(root())
            .args(["build", "-q", "-p", "twin"])
            .args(if release { &["--release"][..] } else { &[][..] })
            .status()
            .expect("run cargo build");
        assert!(status.success(), "cargo build -p twin failed");
        assert!(bin.exists(), "no twin binary at {}", bin.display());
        bin
    })
    .clone()
}

/// Checks `rrd` with rerun's own reader (`rerun rrd verify`, the venv's
/// rerun-sdk); fails the test with its output unless it verifies.
pub fn rrd_verify(rrd: &Path) {
    let o = Command::new(python().with_file_name("rerun"))
        .env("CI", "1")
        .args(["rrd", "verify"])
        .arg(rrd)
        .output()
        .unwrap_or_else(|e| panic!("cannot run rerun: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.status.success() && text.contains("1 file verified"),
        "rerun rrd verify {}:\n{text}",
        rrd.display()
    );
}

/// Runs `twin` with `args` from the workspace root.
#[must_use]
pub fn twin(args: &[&str]) -> Output {
    Command::new(twin_bin())
        .current_dir(root())
        .args(args)
        .output()
        .expect("run twin")
}

/// Runs `twin` with `args` and extra environment variables.
#[must_use]
pub fn twin_env(args: &[&str], env: &[(&str, &std::ffi::OsStr)]) -> Output {
    let mut cmd = Command::new(twin_bin());
    cmd.current_dir(root()).args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run twin")
}

/// Runs `twin` and returns its stdout, failing the test on a non-zero exit.
#[must_use]
pub fn twin_ok(args: &[&str]) -> String {
    let out = twin(args);
    assert!(
        out.status.success(),
        "twin {args:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// The Python of the venv with the independent readers (`scripts/deps.sh`
/// installs it): `$TWIN_PYTHON`, else `target/pyenv/bin/python`.
#[must_use]
pub fn python() -> PathBuf {
    std::env::var_os("TWIN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/pyenv/bin/python"))
}

/// A fresh temporary folder under the target dir, named after the test.
#[must_use]
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("twin-tests-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// A PNG's size from its IHDR chunk.
pub fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is no PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

/// An RGB image decoded by ffmpeg.
pub struct Rgb {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl Rgb {
    pub fn load(path: &Path) -> Rgb {
        let (width, height) = png_size(path);
        let out = Command::new("ffmpeg")
            .args(["-v", "error", "-i"])
            .arg(path)
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
            .output()
            .expect("run ffmpeg");
        assert!(
            out.status.success(),
            "ffmpeg cannot decode {}",
            path.display()
        );
        assert_eq!(out.stdout.len(), (width * height * 3) as usize);
        Rgb {
            width,
            height,
            data: out.stdout,
        }
    }

    pub fn at(&self, x: i64, y: i64) -> Option<[u8; 3]> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        let i = ((y as usize) * self.width as usize + x as usize) * 3;
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }

    /// Pixels within `radius_px` of `centre` whose colour is within `tol` of `c`.
    pub fn count_near(&self, centre: [f64; 2], radius_px: f64, c: [u8; 3], tol: i32) -> usize {
        let r = radius_px.ceil() as i64;
        let (cx, cy) = (centre[0].round() as i64, centre[1].round() as i64);
        let mut n = 0;
        for y in cy - r..=cy + r {
            for x in cx - r..=cx + r {
                let d = ((x - cx) as f64).hypot((y - cy) as f64);
                let close = self.at(x, y).is_some_and(|p| {
                    c.iter()
                        .zip(p)
                        .all(|(a, b)| (i32::from(*a) - i32::from(b)).abs() <= tol)
                });
                n += usize::from(d <= radius_px && close);
            }
        }
        n
    }

    /// Pixels within `radius_px` of `centre` that differ from `other`'s.
    pub fn changed_near(&self, other: &Rgb, centre: [f64; 2], radius_px: f64) -> usize {
        let r = radius_px.ceil() as i64;
        let (cx, cy) = (centre[0].round() as i64, centre[1].round() as i64);
        let mut n = 0;
        for y in cy - r..=cy + r {
            for x in cx - r..=cx + r {
                let d = ((x - cx) as f64).hypot((y - cy) as f64);
                let differ = match (self.at(x, y), other.at(x, y)) {
                    (Some(a), Some(b)) => a.iter().zip(b).any(|(p, q)| p.abs_diff(q) > 40),
                    _ => false,
                };
                n += usize::from(d <= radius_px && differ);
            }
        }
        n
    }
}

/// A V2 script for `--cycle` runs: 3 robots go round for `iterations` iterations
/// from fixed initial conditions.
#[must_use]
pub fn cycle3_script(iterations: u32) -> String {
    format!(
        r#"
import numpy as np
import rps.robotarium as robotarium

N = 3
initial = np.array([[-0.4, 0.0, 0.4], [0.0, 0.3, 0.0], [0.0, 1.5708, 3.1416]])
r = robotarium.Robotarium(number_of_robots=N, show_figure=False, initial_conditions=initial, sim_in_real_time=False)
for k in range({iterations}):
    x = r.get_poses()
    r.set_velocities(np.arange(N), np.array([[0.05, 0.05, 0.05], [0.2, -0.2, 0.2]]))
    r.step()
r.call_at_scripts_end()
"#
    )
}
