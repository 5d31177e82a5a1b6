//! The workers: verifiers take submitted experiments through `twin verify`,
//! run workers take queued ones (first come, first served) through
//! `twin run`. Each stage works in a fresh attempt folder and moves it into
//! place only when complete, then makes the transition: a crash at any point
//! leaves the experiment in a state recovery puts back.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use serde_json::{Value, json};

use crate::error::ServeError;
use crate::experiments::{self, Changes, Experiment, Kind};
use crate::process::{self, Ended};
use crate::service::Service;
use crate::state::State;
use crate::verdict::{self, VerificationFile};

/// Exit codes of `twin` (see the README).
mod exit {
    pub const BAD_INPUT: i32 = 2;
    pub const SCRIPT_FAILED: i32 = 3;
    pub const LIMIT: i32 = 4;
    pub const PROTOCOL: i32 = 5;
}

/// Starts the verifiers and the run workers.
pub fn start(svc: &Arc<Service>) -> Vec<JoinHandle<()>> {
    let mut handles = Vec::new();
    for i in 0..svc.config.verifiers {
        let svc = Arc::clone(svc);
        handles.push(
            std::thread::Builder::new()
                .name(format!("verifier-{i}"))
                .spawn(move || work(&svc, State::Submitted, State::Verifying, verify))
                .expect("spawn a verifier"),
        );
    }
    for i in 0..svc.config.workers {
        let svc = Arc::clone(svc);
        handles.push(
            std::thread::Builder::new()
                .name(format!("runner-{i}"))
                .spawn(move || work(&svc, State::Queued, State::Running, run))
                .expect("spawn a runner"),
        );
    }
    handles
}

type Stage = fn(&Service, &Experiment) -> Result<(), ServeError>;

/// One worker's loop: take the next experiment waiting in `from`, work on
/// it, until the service stops.
fn work(svc: &Service, from: State, to: State, stage: Stage) {
    while !svc.is_stopping() {
        let next = experiments::claim_next(&svc.db, svc.clock.as_ref(), from, to);
        match next {
            Ok(Some(e)) => {
                svc.announce(&e, to, None);
                if let Err(err) = stage(svc, &e) {
                    let reason = format!("the service failed: {err}");
                    eprintln!("twin serve: experiment {}: {reason}", e.id);
                    let changes = Changes {
                        reason: Some(reason),
                        ..Changes::default()
                    };
                    let _ = svc.transition(&e, to, State::Failed, &changes);
                }
            }
            Ok(None) => svc.doorbell.wait(Duration::from_secs(1)),
            Err(err) => {
                eprintln!("twin serve: {err}");
                svc.doorbell.wait(Duration::from_secs(1));
            }
        }
    }
}

/// Whether `e` was asked to stop (cancelled), read from its row.
fn cancel_requested(svc: &Service, e: &Experiment) -> bool {
    experiments::get_by_seq(&svc.db, e.seq)
        .ok()
        .flatten()
        .is_some_and(|e| e.cancel_requested)
}

/// The `twin` arguments every stage passes: the main file, the world and
/// the script's options.
fn experiment_args(svc: &Service, e: &Experiment, dir: &Path) -> Vec<std::ffi::OsString> {
    let s = &e.settings;
    let upload = dir.join("upload");
    let mut a: Vec<std::ffi::OsString> = vec![upload.join(&s.main).into()];
    if s.kind == Kind::Script {
        a.extend(["--robots".into(), s.robots.to_string().into()]);
        a.extend(["--duration-s".into(), format!("{}", s.duration_s).into()]);
        a.extend(["--rps-api".into(), s.api.name().into()]);
        a.extend(["--python".into(), svc.python.clone().into_os_string()]);
        if !s.barriers {
            a.extend(["--scene".into(), dir.join("world.toml").into()]);
        }
        for f in &s.files {
            a.extend(["--file".into(), upload.join(f).into()]);
        }
    }
    a
}

/// A `twin` command with the service's cache.
fn twin(svc: &Service, cwd: &Path) -> Command {
    let mut cmd = Command::new(&svc.config.twin_bin);
    cmd.current_dir(cwd).env("TWIN_CACHE_DIR", &svc.cache_dir);
    cmd
}

/// What an interrupted stage does: a stop puts the experiment back (to
/// `back`), a cancel cancels it.
fn interrupted(svc: &Service, e: &Experiment, from: State, back: State) -> Result<(), ServeError> {
    if cancel_requested(svc, e) {
        let reason = experiments::get_by_seq(&svc.db, e.seq)?
            .and_then(|e| e.reason)
            .unwrap_or_else(|| "cancelled".into());
        let changes = Changes {
            reason: Some(reason),
            ..Changes::default()
        };
        svc.transition(e, from, State::Cancelled, &changes)?;
    } else {
        let changes = Changes {
            reason: Some("the server stopped; it will be taken up again when it starts".into()),
            ..Changes::default()
        };
        svc.transition(e, from, back, &changes)?;
    }
    Ok(())
}

fn fail_or_reject(
    svc: &Service,
    e: &Experiment,
    to: State,
    reason: String,
) -> Result<(), ServeError> {
    let changes = Changes {
        reason: Some(reason),
        ..Changes::default()
    };
    svc.transition(e, State::Verifying, to, &changes)?;
    Ok(())
}

/// The verification stage: `twin verify --json`, then the decision.
fn verify(svc: &Service, e: &Experiment) -> Result<(), ServeError> {
    let dir = svc.blobs.dir(&e.id);
    let attempt = svc.blobs.attempt(&e.id, "verify")?;
    let s = &e.settings;
    let mut cmd = twin(svc, &dir);
    cmd.arg("verify")
        .args(experiment_args(svc, e, &dir))
        .args(["--runs", &svc.config.runs_for(s.barriers).to_string()])
        .args(["--jobs", &svc.config.verification_jobs.to_string()])
        .arg("--out")
        .arg(&attempt)
        .arg("--json")
        .args(svc.config.executor.args(true));
    if s.kind == Kind::Script {
        cmd.args(["--max-wall-s", &svc.config.process_wall_s.to_string()]);
    }
    let log = attempt.join("verify.log");
    let mut child =
        process::spawn(cmd, &log).map_err(|err| ServeError::io(&svc.config.twin_bin, err))?;
    let limit = Duration::from_secs(svc.config.process_wall_s);
    let ended = process::wait(&mut child, limit, &|| {
        svc.is_stopping() || cancel_requested(svc, e)
    });
    let status = match ended {
        Ended::Interrupted => return interrupted(svc, e, State::Verifying, State::Submitted),
        Ended::TimedOut => {
            svc.blobs.publish(&e.id, &attempt, "verification")?;
            return fail_or_reject(
                svc,
                e,
                State::Failed,
                format!("its verification took longer than {} s", limit.as_secs()),
            );
        }
        Ended::Exited(status) => status,
    };
    // The log goes with the verification, whatever its outcome. `--json`
    // printed the result on stdout, into the log: the file is the record.
    let code = status.code();
    let text = process::error_text(&log);
    if code != Some(0) {
        svc.blobs.publish(&e.id, &attempt, "verification")?;
        return match code {
            Some(exit::BAD_INPUT) => fail_or_reject(
                svc,
                e,
                State::Rejected,
                format!("the twin cannot run it: {text}"),
            ),
            Some(exit::SCRIPT_FAILED | exit::LIMIT | exit::PROTOCOL) => fail_or_reject(
                svc,
                e,
                State::Rejected,
                format!(
                    "it failed in verification (as the testbed's verifier would refuse it): {text}"
                ),
            ),
            _ => fail_or_reject(
                svc,
                e,
                State::Failed,
                format!("twin verify ended with {status}: {text}"),
            ),
        };
    }
    let path = attempt.join("verification.json");
    let file: VerificationFile = std::fs::read_to_string(&path)
        .map_err(|err| ServeError::io(&path, err))
        .and_then(|t| {
            serde_json::from_str(&t)
                .map_err(|err| ServeError::io(&path, std::io::Error::other(err)))
        })?;
    let decision = verdict::decide(&file, s.barriers, s.api, &svc.config.testbed);
    let digest = serde_json::to_value(&decision).expect("decisions serialize");
    crate::blobs::write_atomic(
        &attempt.join("verdict.json"),
        serde_json::to_string_pretty(&digest)
            .expect("json")
            .as_bytes(),
    )?;
    svc.blobs.publish(&e.id, &attempt, "verification")?;
    let (to, reason) = if decision.accepted {
        (State::Queued, None)
    } else {
        (State::Rejected, Some(decision.rejections.join("; ")))
    };
    let changes = Changes {
        reason,
        verdict: Some(digest),
        ..Changes::default()
    };
    svc.transition(e, State::Verifying, to, &changes)?;
    Ok(())
}

/// The run stage: `twin run` into an attempt folder, moved into place as
/// `result/`.
fn run(svc: &Service, e: &Experiment) -> Result<(), ServeError> {
    let dir = svc.blobs.dir(&e.id);
    let attempt = svc.blobs.attempt(&e.id, &format!("run-{}", e.attempts))?;
    let s = &e.settings;
    let mut cmd = twin(svc, &dir);
    cmd.arg("run")
        .args(experiment_args(svc, e, &dir))
        .arg("--out")
        .arg(&attempt);
    if svc.config.rrd {
        cmd.arg("--rrd").arg(attempt.join("run.rrd"));
    }
    if svc.config.video {
        cmd.arg("--video").arg(attempt.join("run.mp4"));
    }
    if let Some(seed) = s.seed {
        cmd.args(["--seed", &seed.to_string()]);
    }
    if s.kind == Kind::Script {
        cmd.args(["--max-wall-s", &svc.config.process_wall_s.to_string()]);
    }
    if svc.config.cycle {
        cmd.arg("--cycle");
    }
    if s.mixed
        && let Some(bridge) = &svc.config.bridge
    {
        // A mixed run drives this machine's robots: it runs here whatever
        // the executor.
        cmd.arg("--bridge").arg(bridge);
    } else {
        cmd.args(svc.config.executor.args(false));
    }
    let log = attempt.join("run.log");
    let mut child =
        process::spawn(cmd, &log).map_err(|err| ServeError::io(&svc.config.twin_bin, err))?;
    // The run's own limit, with time to render the video after it.
    let limit = Duration::from_secs(svc.config.process_wall_s + 600);
    let ended = process::wait(&mut child, limit, &|| {
        svc.is_stopping() || cancel_requested(svc, e)
    });
    let (to, reason) = match ended {
        Ended::Interrupted => return interrupted(svc, e, State::Running, State::Queued),
        Ended::TimedOut => (
            State::Failed,
            Some(format!("the run took longer than {} s", limit.as_secs())),
        ),
        Ended::Exited(status) if status.success() => (State::Done, None),
        Ended::Exited(status) => {
            let text = process::error_text(&log);
            let what = match status.code() {
                Some(exit::SCRIPT_FAILED) => "the script failed",
                Some(exit::LIMIT) => "the script hit a limit",
                Some(exit::PROTOCOL) => "the script broke the link's protocol",
                Some(exit::BAD_INPUT) => "the twin refused to run it",
                _ => "the twin failed",
            };
            (State::Failed, Some(format!("{what} ({status}): {text}")))
        }
    };
    let outcome = outcome(&attempt.join("summary.json"));
    svc.blobs.publish(&e.id, &attempt, "result")?;
    let changes = Changes {
        reason,
        outcome,
        ..Changes::default()
    };
    svc.transition(e, State::Running, to, &changes)?;
    Ok(())
}

/// The digest of a run's `summary.json`: damage, scores, checks, verdict,
/// how the script ended.
fn outcome(summary: &PathBuf) -> Option<Value> {
    let s: Value = serde_json::from_str(&std::fs::read_to_string(summary).ok()?).ok()?;
    let robots: Vec<Value> = s["robots"]
        .as_array()
        .map(|r| {
            r.iter()
                .map(|r| json!({"id": r["id"], "damage_j": r["damage_j"], "safety_score": r["safety_score"]}))
                .collect()
        })
        .unwrap_or_default();
    Some(json!({
        "steps": s["steps"],
        "sim_time_s": s["sim_time_s"],
        "damage_j": s["damage_j"],
        "safety_score": s["safety_score"],
        "may_run_without_barriers": s["may_run_without_barriers"],
        "min_pair_distance_m": s["min_pair_distance_m"],
        "robots": robots,
        "checks": s["checks"],
        "verdict": s["verdict"]["message"],
        "script": if s["script"].is_object() {
            json!({"iterations": s["script"]["iterations"], "message": s["script"]["message"]})
        } else {
            Value::Null
        },
    }))
}
