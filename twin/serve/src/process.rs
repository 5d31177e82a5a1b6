//! The workers' child processes (`twin verify`, `twin run`): each in its own
//! process group, killed with the server (`PR_SET_PDEATHSIG`), watched for a
//! cancel, a stop and a wall-clock limit.

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How a child ended.
#[derive(Debug)]
pub enum Ended {
    /// It exited by itself.
    Exited(ExitStatus),
    /// `interrupt` said to stop it, and it was killed.
    Interrupted,
    /// It ran past its wall-clock limit and was killed.
    TimedOut,
}

/// Starts `cmd` with stdout and stderr into `log`, in its own process group,
/// to be killed if this thread's process dies.
///
/// Call it from a thread that outlives the child: the kernel's parent-death
/// signal follows the thread that forked.
pub fn spawn(mut cmd: Command, log: &Path) -> std::io::Result<Child> {
    let out = File::create(log)?;
    let err = out.try_clone()?;
    cmd.stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .process_group(0);
    // SAFETY: prctl is async-signal-safe; nothing else runs before exec.
    unsafe {
        cmd.pre_exec(|| {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.spawn()
}

/// Waits for `child`, polling `interrupt` every 100 ms; kills its process
/// group when `interrupt` says so or after `limit`.
pub fn wait(child: &mut Child, limit: Duration, interrupt: &dyn Fn() -> bool) -> Ended {
    let started = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Ended::Exited(status),
            Ok(None) => {}
            Err(_) => {
                kill_group(child);
                return Ended::Interrupted;
            }
        }
        if interrupt() {
            kill_group(child);
            return Ended::Interrupted;
        }
        if started.elapsed() > limit {
            kill_group(child);
            return Ended::TimedOut;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// SIGTERM to the child's group, SIGKILL after 3 s, then reaps it.
fn kill_group(child: &mut Child) {
    let pgid = child.id() as i32;
    // SAFETY: signalling our own child's process group.
    unsafe { libc::kill(-pgid, libc::SIGTERM) };
    let deadline = Instant::now() + Duration::from_secs(3);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            // The group may hold more (grandchildren in the same group).
            unsafe { libc::kill(-pgid, libc::SIGKILL) };
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    unsafe { libc::kill(-pgid, libc::SIGKILL) };
    let _ = child.wait();
}

/// What the twin said went wrong: from its last `error: ` line to the end
/// of `log` (at most 4000 characters), else the log's last lines.
#[must_use]
pub fn error_text(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let from = text
        .match_indices("error: ")
        .filter(|(i, _)| *i == 0 || text.as_bytes()[i - 1] == b'\n')
        .last()
        .map(|(i, _)| i + "error: ".len());
    let tail = match from {
        Some(i) => text[i..].trim().to_string(),
        None => {
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(8)..].join("\n")
        }
    };
    let mut cut: String = tail.chars().take(4000).collect();
    if cut.len() < tail.len() {
        cut.push_str(" ...");
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stopped_child_dies_with_its_group() {
        let dir = std::env::temp_dir().join(format!("twin-serve-proc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("sleep.log");
        let mut cmd = Command::new("sh");
        // A grandchild in the same group must go too.
        cmd.args(["-c", "sleep 30 & echo started; wait"]);
        let mut child = spawn(cmd, &log).unwrap();
        let t = Instant::now();
        let ended = wait(&mut child, Duration::from_secs(60), &|| {
            t.elapsed() > Duration::from_millis(300)
        });
        assert!(matches!(ended, Ended::Interrupted), "{ended:?}");
        assert!(t.elapsed() < Duration::from_secs(10));
        let mut cmd = Command::new("sh");
        cmd.args(["-c", "exit 3"]);
        let mut child = spawn(cmd, &log).unwrap();
        let Ended::Exited(s) = wait(&mut child, Duration::from_secs(60), &|| false) else {
            panic!()
        };
        assert_eq!(s.code(), Some(3));
        let mut cmd = Command::new("sleep");
        cmd.arg("30");
        let mut child = spawn(cmd, &log).unwrap();
        assert!(matches!(
            wait(&mut child, Duration::from_millis(200), &|| false),
            Ended::TimedOut
        ));
    }

    #[test]
    fn the_twins_error_is_found_in_its_log() {
        let dir = std::env::temp_dir().join(format!("twin-serve-err-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("run.log");
        std::fs::write(
            &log,
            "steps 10\nwarning: x\nerror: the script raised ZeroDivisionError\n    1 / 0\n",
        )
        .unwrap();
        assert_eq!(
            error_text(&log),
            "the script raised ZeroDivisionError\n    1 / 0"
        );
        std::fs::write(&log, "a\nb\n").unwrap();
        assert_eq!(error_text(&log), "a\nb");
    }
}
