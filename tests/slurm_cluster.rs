//! A throwaway single-node Slurm cluster for the tests that need a real
//! one (scripts/slurm-cluster.sh: generated munge key, proctrack/linuxproc,
//! task/none, everything in one folder), stopped when dropped.

use std::path::{Path, PathBuf};
use std::process::Command;

use twin_tests::root;

/// The cluster, stopped when dropped (also when the test panics).
pub struct Cluster {
    pub dir: PathBuf,
    /// Its `slurm.conf` (`SLURM_CONF` for every Slurm command).
    pub conf: PathBuf,
}

impl Cluster {
    /// Starts a cluster in `dir`; `None` when `TWIN_SKIP_SLURM=1` skips
    /// the tests on purpose. Fails the test, saying what is missing, when it
    /// cannot start.
    pub fn start(dir: &Path) -> Option<Self> {
        if std::env::var_os("TWIN_SKIP_SLURM").is_some_and(|v| v == "1") {
            eprintln!("TWIN_SKIP_SLURM=1: the real-Slurm test is skipped");
            return None;
        }
        let script = root().join("scripts/slurm-cluster.sh");
        let o = Command::new(&script)
            .args(["start", dir.to_str().unwrap()])
            .output()
            .expect("run scripts/slurm-cluster.sh");
        let cluster = Self {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
        };
        assert!(
            o.status.success(),
            "could not start a single-node Slurm cluster ({}): {}\n\
             This test needs root and the packages slurmctld slurmd slurm-client munge \
             (scripts/deps.sh installs them); set TWIN_SKIP_SLURM=1 to skip it on purpose.",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        );
        Some(cluster)
    }

    /// `program` talking to this cluster.
    pub fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(root().join("scripts/slurm-cluster.sh"))
            .args(["stop", self.dir.to_str().unwrap()])
            .status();
    }
}
