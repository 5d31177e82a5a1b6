//! The script's process: a Python interpreter in its own working
//! directory and process group, with resource limits, its output captured
//! (bounded) into a log, the link on a socket pair, and the files it writes
//! returned.

use std::collections::BTreeMap;
use std::fs;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixStream;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use serde::Serialize;

use crate::session::{Ending, Observer, SessionOptions, SessionOutcome, serve};

/// The file descriptor the link has in the child.
pub const LINK_FD: i32 = 3;

/// Limits on the script's process.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Address space (bytes), `RLIMIT_AS`.
    pub memory_bytes: Option<u64>,
    /// CPU time (s), `RLIMIT_CPU`.
    pub cpu_s: Option<u64>,
    /// Largest file the script may write (bytes), `RLIMIT_FSIZE`.
    pub file_bytes: Option<u64>,
    /// Output kept in the log (bytes); past it the script is stopped.
    pub output_bytes: u64,
    /// Data files returned, in all (bytes).
    pub data_bytes: u64,
}

impl Default for Limits {
    /// 4 GiB of memory, 960 s of CPU (the 900 s wall-clock cap and a
    /// margin), 256 MiB per file, 16 MiB of output, 1 GiB of data files.
    fn default() -> Self {
        Self {
            memory_bytes: Some(4 << 30),
            cpu_s: Some(960),
            file_bytes: Some(256 << 20),
            output_bytes: 16 << 20,
            data_bytes: 1 << 30,
        }
    }
}

/// One script to run.
#[derive(Debug, Clone)]
pub struct ScriptJob {
    /// The main script.
    pub script: PathBuf,
    /// Extra files copied next to it (by file name).
    pub files: Vec<PathBuf>,
    /// The interpreter.
    pub python: PathBuf,
    /// Folder holding the `rps` package (put on `PYTHONPATH`).
    pub package_dir: PathBuf,
    /// Where matplotlib keeps its font cache between runs.
    pub mpl_config_dir: Option<PathBuf>,
    pub options: SessionOptions,
    pub limits: Limits,
    /// Where the script's output goes (`log.txt`); `None` discards it.
    pub log_path: Option<PathBuf>,
    /// Where the files the script writes go; `None` discards them.
    pub data_dir: Option<PathBuf>,
    /// Run the script and the twin's side of the link on this CPU: they
    /// take turns, and a wake-up on the same core costs a fraction of one
    /// across cores (21 us against 60-190 us a round trip on a 2-core VM).
    pub cpu: Option<usize>,
}

/// How the child process ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ChildExit {
    /// Its exit status, if it exited.
    pub code: Option<i32>,
    /// The signal that ended it, if one did.
    pub signal: Option<i32>,
}

impl ChildExit {
    /// In words: `exit status 1`, `killed by signal 9 (SIGKILL)`.
    #[must_use]
    pub fn describe(&self) -> String {
        match (self.code, self.signal) {
            (Some(c), _) => format!("exit status {c}"),
            (None, Some(s)) => format!("killed by signal {s} ({})", signal_name(s)),
            _ => "unknown".into(),
        }
    }
}

fn signal_name(s: i32) -> &'static str {
    match s {
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGXCPU => "SIGXCPU: the CPU time limit",
        libc::SIGXFSZ => "SIGXFSZ: the file size limit",
        libc::SIGABRT => "SIGABRT",
        libc::SIGTERM => "SIGTERM",
        _ => "signal",
    }
}

/// The script's log.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LogInfo {
    pub path: Option<PathBuf>,
    /// Bytes the script wrote to stdout and stderr.
    pub bytes: u64,
    /// The output passed the limit: the rest was dropped and the script stopped.
    pub truncated: bool,
}

/// What running a script did.
pub struct ScriptRun {
    pub outcome: SessionOutcome,
    pub exit: ChildExit,
    pub log: LogInfo,
    /// Files the script wrote, where they were copied.
    pub data_files: Vec<PathBuf>,
    /// Data files left out (over the size limit).
    pub data_skipped: Vec<String>,
    pub wall_time_s: f64,
}

/// Why a script could not be started.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot read the script {path}: {source}")]
    Script {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot copy {path} next to the script: {source}")]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot start the interpreter {python}: {source}")]
    Spawn {
        python: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot set up the script's process: {0}")]
    Io(#[from] std::io::Error),
}

/// Runs `job` to its end (or its limits), with `observer` on the session.
pub fn run(job: &ScriptJob, observer: &mut dyn Observer) -> Result<ScriptRun, StartError> {
    let started = Instant::now();
    let work = tempfile::Builder::new().prefix("twin-script-").tempdir()?;
    let name = job
        .script
        .file_name()
        .map_or_else(|| "script.py".into(), |n| n.to_os_string());
    fs::copy(&job.script, work.path().join(&name)).map_err(|source| StartError::Script {
        path: job.script.clone(),
        source,
    })?;
    for f in &job.files {
        let Some(fname) = f.file_name() else { continue };
        fs::copy(f, work.path().join(fname)).map_err(|source| StartError::File {
            path: f.clone(),
            source,
        })?;
    }
    let before = snapshot(work.path());

    let (parent, child_end) = UnixStream::pair()?;
    let (out_reader, out_writer) = std::io::pipe()?;
    let mut cmd = Command::new(&job.python);
    cmd.arg(&name)
        .current_dir(work.path())
        .env_clear()
        .envs(base_env())
        .env("PYTHONPATH", &job.package_dir)
        .env("PYTHONUNBUFFERED", "1")
        .env("PYTHONNOUSERSITE", "1")
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("MPLBACKEND", "Agg")
        .env("OPENBLAS_NUM_THREADS", "1")
        .env("OMP_NUM_THREADS", "1")
        .env("MKL_NUM_THREADS", "1")
        .env("TWIN_LINK_FD", LINK_FD.to_string())
        .env("TWIN_RPS_API", job.options.api.name())
        .env("TWIN_SEED", job.options.seed.to_string())
        .stdin(Stdio::null())
        .stdout(out_writer.try_clone()?)
        .stderr(out_writer)
        .process_group(0);
    if let Some(dir) = &job.mpl_config_dir {
        let _ = fs::create_dir_all(dir);
        cmd.env("MPLCONFIGDIR", dir);
    }
    let fd = child_end.as_raw_fd();
    let limits = job.limits.clone();
    let cpu = job.cpu.filter(|c| *c < libc::CPU_SETSIZE as usize);
    // SAFETY: only async-signal-safe calls (dup2, fcntl, setrlimit) run
    // between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if fd == LINK_FD {
                let flags = libc::fcntl(fd, libc::F_GETFD);
                if flags < 0 || libc::fcntl(fd, libc::F_SETFD, flags & !libc::FD_CLOEXEC) < 0 {
                    return Err(std::io::Error::last_os_error());
                }
            } else if libc::dup2(fd, LINK_FD) < 0 {
                return Err(std::io::Error::last_os_error());
            }
            let set = |resource, value: Option<u64>, slack: u64| {
                if let Some(v) = value {
                    let lim = libc::rlimit {
                        rlim_cur: v as libc::rlim_t,
                        rlim_max: v.saturating_add(slack) as libc::rlim_t,
                    };
                    if libc::setrlimit(resource, &lim) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            };
            set(libc::RLIMIT_AS, limits.memory_bytes, 0)?;
            set(libc::RLIMIT_CPU, limits.cpu_s, 5)?;
            set(libc::RLIMIT_FSIZE, limits.file_bytes, 0)?;
            set(libc::RLIMIT_CORE, Some(0), 0)?;
            if let Some(c) = cpu {
                // Best effort: a CPU outside the allowed set is ignored.
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(c, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().map_err(|source| StartError::Spawn {
        python: job.python.clone(),
        source,
    })?;
    // The parent's copies of the child's ends: dropped, so EOF comes when
    // the child's side closes.
    drop(cmd);
    drop(child_end);
    let pgid = child.id() as i32;

    let stop = Arc::new(AtomicBool::new(false));
    let log_thread = {
        let stop = Arc::clone(&stop);
        let path = job.log_path.clone();
        let cap = job.limits.output_bytes;
        std::thread::spawn(move || capture(out_reader, path, cap, pgid, &stop))
    };

    let pinned = cpu.and_then(pin_thread);
    let outcome = serve(parent, &job.options, observer, &stop);
    if let Some(previous) = pinned {
        restore_thread(&previous);
    }

    // A script that said goodbye is exiting, one told the run is over
    // prints why and exits: give it a moment, then stop the whole process
    // group whatever it is doing.
    let grace = match outcome.ending {
        Ending::Finished { .. } => Duration::from_secs(5),
        Ending::IterationCap { .. } | Ending::WallClock { .. } | Ending::Protocol { .. } => {
            Duration::from_secs(1)
        }
        _ => Duration::ZERO,
    };
    let status = wait_then_kill(&mut child, pgid, grace)?;
    let mut log = log_thread.join().unwrap_or_default();
    log.path.clone_from(&job.log_path);
    let mut outcome = outcome;
    if log.truncated && !matches!(outcome.ending, Ending::Stopped { .. }) {
        // The output limit stopped it, whatever the session saw last.
        outcome.ending = Ending::Stopped {
            message: output_limit_message(job.limits.output_bytes),
        };
    } else if let Ending::Stopped { message } = &mut outcome.ending
        && log.truncated
    {
        *message = output_limit_message(job.limits.output_bytes);
    }

    // The log ends with the twin's word on how the run ended, unless the
    // script finished as it should.
    let ended_otherwise = !outcome.ending.is_normal() || status.code() != Some(0);
    if ended_otherwise
        && let Some(path) = &job.log_path
        && let Ok(mut f) = fs::OpenOptions::new().append(true).open(path)
    {
        let _ = writeln!(
            f,
            "\n[twin] {} ({})",
            crate::session::describe(&outcome.ending),
            ChildExit {
                code: status.code(),
                signal: status.signal()
            }
            .describe()
        );
    }

    let (data_files, data_skipped) = match &job.data_dir {
        Some(dir) => collect(work.path(), &before, dir, job.limits.data_bytes)?,
        None => (Vec::new(), Vec::new()),
    };
    Ok(ScriptRun {
        outcome,
        exit: ChildExit {
            code: status.code(),
            signal: status.signal(),
        },
        log,
        data_files,
        data_skipped,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// Pins the calling thread to `cpu`; returns the mask it had.
fn pin_thread(cpu: usize) -> Option<libc::cpu_set_t> {
    // SAFETY: plain affinity calls on the calling thread with valid sets.
    unsafe {
        let mut old: libc::cpu_set_t = std::mem::zeroed();
        let size = std::mem::size_of::<libc::cpu_set_t>();
        if libc::sched_getaffinity(0, size, &mut old) != 0 || !libc::CPU_ISSET(cpu, &old) {
            return None;
        }
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        (libc::sched_setaffinity(0, size, &set) == 0).then_some(old)
    }
}

fn restore_thread(mask: &libc::cpu_set_t) {
    // SAFETY: restores a mask read from this thread.
    unsafe {
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), mask);
    }
}

/// The CPUs this thread may run on, in order.
#[must_use]
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: reads this thread's affinity mask.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

fn output_limit_message(cap: u64) -> String {
    format!(
        "the script's output passed the limit of {} MiB; the twin stopped it (the log keeps the first {} MiB)",
        cap >> 20,
        cap >> 20
    )
}

/// What the child inherits of the twin's environment.
fn base_env() -> Vec<(String, String)> {
    ["PATH", "HOME", "LANG", "LC_ALL", "TZ", "TMPDIR", "USER"]
        .iter()
        .filter_map(|k| std::env::var(k).ok().map(|v| ((*k).to_string(), v)))
        .collect()
}

/// Copies the child's output into the log, up to `cap` bytes; past it,
/// notes the cut, stops the session and kills the process group.
fn capture(
    mut out: std::io::PipeReader,
    path: Option<PathBuf>,
    cap: u64,
    pgid: i32,
    stop: &AtomicBool,
) -> LogInfo {
    let mut file = path.as_ref().and_then(|p| fs::File::create(p).ok());
    let mut info = LogInfo::default();
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        let k = match out.read(&mut buf) {
            Ok(0) => break,
            Ok(k) => k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => break,
        };
        let keep = (cap.saturating_sub(info.bytes) as usize).min(k);
        if let Some(f) = &mut file {
            let _ = f.write_all(&buf[..keep]);
        }
        info.bytes += k as u64;
        if keep < k && !info.truncated {
            info.truncated = true;
            if let Some(f) = &mut file {
                let _ = writeln!(f, "\n[twin] {}", output_limit_message(cap));
            }
            stop.store(true, Ordering::Relaxed);
            // SAFETY: kill(2) on the child's own process group.
            unsafe {
                libc::kill(-pgid, libc::SIGKILL);
            }
        }
    }
    if let Some(f) = &mut file {
        let _ = f.flush();
    }
    info
}

/// Waits up to `grace` for the child, then kills its process group, and
/// reaps it.
fn wait_then_kill(
    child: &mut std::process::Child,
    pgid: i32,
    grace: Duration,
) -> std::io::Result<std::process::ExitStatus> {
    let until = Instant::now() + grace;
    loop {
        if let Some(status) = child.try_wait()? {
            // Grandchildren the script left behind go too.
            // SAFETY: kill(2) on the child's own process group.
            unsafe {
                libc::kill(-pgid, libc::SIGKILL);
            }
            return Ok(status);
        }
        if Instant::now() >= until {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // SAFETY: kill(2) on the child's own process group.
    unsafe {
        libc::kill(-pgid, libc::SIGKILL);
    }
    child.wait()
}

/// Size and modification time of every file under `dir`, by relative path.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, Option<SystemTime>)> {
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut |rel, meta| {
        out.insert(rel.to_path_buf(), (meta.len(), meta.modified().ok()));
    });
    out
}

fn walk(root: &Path, dir: &Path, f: &mut dyn FnMut(&Path, &fs::Metadata)) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<_> = entries.flatten().collect();
    entries.sort_by_key(fs::DirEntry::file_name);
    for e in entries {
        let path = e.path();
        let Ok(meta) = fs::symlink_metadata(&path) else {
            continue;
        };
        let name = e.file_name();
        if name == "__pycache__" {
            continue;
        }
        if meta.is_dir() {
            walk(root, &path, f);
        } else if meta.is_file() {
            let rel = path.strip_prefix(root).expect("under root");
            f(rel, &meta);
        }
    }
}

/// Copies the files that are new or changed since `before` into `dest`,
/// up to `cap` bytes in all; returns the copies and what was left out.
fn collect(
    work: &Path,
    before: &BTreeMap<PathBuf, (u64, Option<SystemTime>)>,
    dest: &Path,
    cap: u64,
) -> std::io::Result<(Vec<PathBuf>, Vec<String>)> {
    let mut changed = Vec::new();
    walk(work, work, &mut |rel, meta| {
        let now = (meta.len(), meta.modified().ok());
        if before.get(rel) != Some(&now) {
            changed.push((rel.to_path_buf(), meta.len()));
        }
    });
    let mut copied = Vec::new();
    let mut skipped = Vec::new();
    let mut total = 0u64;
    for (rel, len) in changed {
        if total + len > cap {
            skipped.push(format!(
                "{} ({len} bytes: over the {} MiB limit on data files)",
                rel.display(),
                cap >> 20
            ));
            continue;
        }
        let to = dest.join(&rel);
        if let Some(parent) = to.parent() {
            fs::create_dir_all(parent)?;
        }
        fs::copy(work.join(&rel), &to)?;
        total += len;
        copied.push(to);
    }
    Ok((copied, skipped))
}
