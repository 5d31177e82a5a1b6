//! Experiments in the database: their rows, their transitions, the queue.
//!
//! Every change of state is a compare-and-set on the experiment's row plus
//! a row in `transitions`, in one transaction: a state is never changed
//! without its record, and two workers never take the same experiment.

use rusqlite::{OptionalExtension, Row, Transaction, params};
use serde::{Deserialize, Serialize};

use twin_core::checks::ApiGeneration;

use crate::clock::{Clock, TimestampMs};
use crate::db::Db;
use crate::error::ServeError;
use crate::state::State;

/// What was submitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// A Python script against the testbed's API.
    Script,
    /// A TOML scene of the twin.
    Scene,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Script => "script",
            Kind::Scene => "scene",
        }
    }
}

/// The experiment's settings as submitted and validated (also written to
/// its folder as `settings.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub kind: Kind,
    /// The main file's name in the upload folder.
    pub main: String,
    /// The extra files' names in the upload folder (sorted).
    pub files: Vec<String>,
    /// Declared robots (scripts; a scene's own count for scenes).
    pub robots: usize,
    /// Declared duration (s) (scripts; the scene's for scenes).
    pub duration_s: f64,
    /// The rps API generation of a script (a scene's robot model's for a
    /// scene: it words and counts the end-of-run checks).
    pub api: ApiGeneration,
    /// Whether the twin's online barriers stay on. Off only with a passing
    /// verification.
    pub barriers: bool,
    /// The run's seed (default: the world's or scene's).
    pub seed: Option<u64>,
    /// A scene with robots of kind `physical`: it runs through the bridge.
    pub mixed: bool,
}

/// One experiment's row.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Order of submission (the database's key).
    pub seq: i64,
    /// The public id (random, 32 hex digits).
    pub id: String,
    pub user_id: i64,
    pub owner: String,
    pub name: String,
    pub settings: Settings,
    pub state: State,
    /// Why it is where it is (failed, rejected, cancelled, re-queued).
    pub reason: Option<String>,
    /// Place in the run queue: the id of the transition that queued it.
    pub queue_seq: Option<i64>,
    /// Runs started.
    pub attempts: u32,
    pub cancel_requested: bool,
    /// The verification's digest (JSON).
    pub verdict: Option<serde_json::Value>,
    /// The run's digest (JSON).
    pub outcome: Option<serde_json::Value>,
    pub submitted: TimestampMs,
    pub updated: TimestampMs,
}

/// One row of `transitions`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Transition {
    pub from: Option<State>,
    pub to: State,
    #[serde(skip)]
    pub at: TimestampMs,
    pub reason: Option<String>,
}

const COLUMNS: &str = "e.seq, e.id, e.user_id, u.name, e.name, e.settings, e.state, e.reason, \
     e.queue_seq, e.attempts, e.cancel_requested, e.verdict, e.outcome, e.submitted_ms, e.updated_ms";

fn json_column(text: Option<String>) -> Option<serde_json::Value> {
    text.and_then(|t| serde_json::from_str(&t).ok())
}

fn from_row(r: &Row<'_>) -> rusqlite::Result<Experiment> {
    let settings: String = r.get(5)?;
    let state: String = r.get(6)?;
    let bad = |i, e: String| {
        rusqlite::Error::FromSqlConversionFailure(i, rusqlite::types::Type::Text, e.into())
    };
    Ok(Experiment {
        seq: r.get(0)?,
        id: r.get(1)?,
        user_id: r.get(2)?,
        owner: r.get(3)?,
        name: r.get(4)?,
        settings: serde_json::from_str(&settings).map_err(|e| bad(5, e.to_string()))?,
        state: state.parse().map_err(|e| bad(6, e))?,
        reason: r.get(7)?,
        queue_seq: r.get(8)?,
        attempts: r.get(9)?,
        cancel_requested: r.get(10)?,
        verdict: json_column(r.get(11)?),
        outcome: json_column(r.get(12)?),
        submitted: TimestampMs(r.get(13)?),
        updated: TimestampMs(r.get(14)?),
    })
}

fn select(filter: &str) -> String {
    format!("SELECT {COLUMNS} FROM experiments e JOIN users u ON u.id = e.user_id {filter}")
}

/// Stores a new experiment in state `submitted`.
pub fn insert(
    db: &Db,
    clock: &dyn Clock,
    id: &str,
    user_id: i64,
    name: &str,
    settings: &Settings,
) -> Result<Experiment, ServeError> {
    let now = clock.now().0;
    let json = serde_json::to_string(settings).expect("settings serialize");
    let seq = db.transaction(|tx| {
        tx.execute(
            "INSERT INTO experiments (id, user_id, kind, name, settings, state, submitted_ms, updated_ms)
             VALUES (?1, ?2, ?3, ?4, ?5, 'submitted', ?6, ?6)",
            params![id, user_id, settings.kind.name(), name, json, now],
        )?;
        let seq = tx.last_insert_rowid();
        tx.execute(
            "INSERT INTO transitions (experiment_seq, from_state, to_state, at_ms) VALUES (?1, NULL, 'submitted', ?2)",
            params![seq, now],
        )?;
        Ok(seq)
    })?;
    Ok(get_by_seq(db, seq)?.expect("just inserted"))
}

/// The experiment with public id `id`.
pub fn get(db: &Db, id: &str) -> Result<Option<Experiment>, ServeError> {
    db.with(|c| {
        c.query_row(&select("WHERE e.id = ?1"), [id], from_row)
            .optional()
    })
}

pub fn get_by_seq(db: &Db, seq: i64) -> Result<Option<Experiment>, ServeError> {
    db.with(|c| {
        c.query_row(&select("WHERE e.seq = ?1"), [seq], from_row)
            .optional()
    })
}

/// Experiments, newest first: `user`'s, or everyone's.
pub fn list(db: &Db, user: Option<i64>, limit: usize) -> Result<Vec<Experiment>, ServeError> {
    db.with(|c| {
        let limit = limit as i64;
        match user {
            Some(u) => {
                let mut st =
                    c.prepare(&select("WHERE e.user_id = ?1 ORDER BY e.seq DESC LIMIT ?2"))?;
                st.query_map(params![u, limit], from_row)?.collect()
            }
            None => {
                let mut st = c.prepare(&select("ORDER BY e.seq DESC LIMIT ?1"))?;
                st.query_map(params![limit], from_row)?.collect()
            }
        }
    })
}

/// Every experiment not yet final, in the order the service takes them:
/// running, queued (first come, first served), verifying, submitted.
pub fn pending(db: &Db) -> Result<Vec<Experiment>, ServeError> {
    db.with(|c| {
        let mut st = c.prepare(&select(
            "WHERE e.state IN ('running', 'queued', 'verifying', 'submitted')
             ORDER BY CASE e.state WHEN 'running' THEN 0 WHEN 'queued' THEN 1 WHEN 'verifying' THEN 2 ELSE 3 END,
                      COALESCE(e.queue_seq, 0), e.seq",
        ))?;
        st.query_map([], from_row)?.collect()
    })
}

/// The place of a queued experiment in the run queue (1: next to run).
pub fn queue_position(db: &Db, e: &Experiment) -> Result<Option<u64>, ServeError> {
    let (State::Queued, Some(q)) = (e.state, e.queue_seq) else {
        return Ok(None);
    };
    let ahead: i64 = db.with(|c| {
        c.query_row(
            "SELECT COUNT(*) FROM experiments WHERE state = 'queued' AND queue_seq < ?1",
            [q],
            |r| r.get(0),
        )
    })?;
    Ok(Some(ahead as u64 + 1))
}

/// Experiments of `user` not yet final.
pub fn active_count(db: &Db, user: i64) -> Result<u64, ServeError> {
    db.with(|c| {
        c.query_row(
            "SELECT COUNT(*) FROM experiments WHERE user_id = ?1 AND state IN ('submitted', 'verifying', 'queued', 'running')",
            [user],
            |r| r.get::<_, i64>(0),
        )
    })
    .map(|n| n as u64)
}

/// An experiment's transitions, oldest first.
pub fn transitions(db: &Db, seq: i64) -> Result<Vec<Transition>, ServeError> {
    db.with(|c| {
        let mut st = c.prepare(
            "SELECT from_state, to_state, at_ms, reason FROM transitions WHERE experiment_seq = ?1 ORDER BY id",
        )?;
        st.query_map([seq], |r| {
            let from: Option<String> = r.get(0)?;
            let to: String = r.get(1)?;
            Ok(Transition {
                from: from.and_then(|s| s.parse().ok()),
                to: to.parse().unwrap_or(State::Failed),
                at: TimestampMs(r.get(2)?),
                reason: r.get(3)?,
            })
        })?
        .collect()
    })
}

/// What else a transition writes on the experiment's row.
#[derive(Debug, Default, Clone)]
pub struct Changes {
    pub reason: Option<String>,
    pub verdict: Option<serde_json::Value>,
    pub outcome: Option<serde_json::Value>,
}

/// Moves experiment `seq` from `from` to `to` if it still is in `from`;
/// returns whether it did. A transition the pipeline does not make is a bug.
pub fn transition(
    db: &Db,
    clock: &dyn Clock,
    seq: i64,
    from: State,
    to: State,
    changes: &Changes,
) -> Result<bool, ServeError> {
    assert!(from.can_become(to), "no transition {from} -> {to}");
    let now = clock.now().0;
    db.transaction(|tx| apply(tx, now, seq, from, to, changes))
}

fn apply(
    tx: &Transaction<'_>,
    now: i64,
    seq: i64,
    from: State,
    to: State,
    changes: &Changes,
) -> rusqlite::Result<bool> {
    let json = |v: &Option<serde_json::Value>| v.as_ref().map(serde_json::Value::to_string);
    let n = tx.execute(
        "UPDATE experiments SET state = ?1, updated_ms = ?2,
             reason = ?3,
             verdict = COALESCE(?4, verdict), outcome = COALESCE(?5, outcome),
             attempts = attempts + CASE WHEN ?1 = 'running' THEN 1 ELSE 0 END
         WHERE seq = ?6 AND state = ?7",
        params![
            to.name(),
            now,
            changes.reason,
            json(&changes.verdict),
            json(&changes.outcome),
            seq,
            from.name()
        ],
    )?;
    if n == 0 {
        return Ok(false);
    }
    tx.execute(
        "INSERT INTO transitions (experiment_seq, from_state, to_state, at_ms, reason) VALUES (?1, ?2, ?3, ?4, ?5)",
        params![seq, from.name(), to.name(), now, changes.reason],
    )?;
    // The first time in the queue fixes the place in it; a run put back
    // after a restart keeps its place (at the front).
    if to == State::Queued {
        let t = tx.last_insert_rowid();
        tx.execute(
            "UPDATE experiments SET queue_seq = COALESCE(queue_seq, ?1) WHERE seq = ?2",
            params![t, seq],
        )?;
    }
    Ok(true)
}

/// Takes the oldest experiment waiting in `from` (submitted: by
/// submission; queued: by place in the queue) into `to`.
pub fn claim_next(
    db: &Db,
    clock: &dyn Clock,
    from: State,
    to: State,
) -> Result<Option<Experiment>, ServeError> {
    assert!(from.can_become(to), "no transition {from} -> {to}");
    let now = clock.now().0;
    let order = if from == State::Queued {
        "queue_seq, seq"
    } else {
        "seq"
    };
    let seq = db.transaction(|tx| {
        let seq: Option<i64> = tx
            .query_row(
                &format!(
                    "SELECT seq FROM experiments WHERE state = ?1 AND cancel_requested = 0 ORDER BY {order} LIMIT 1"
                ),
                [from.name()],
                |r| r.get(0),
            )
            .optional()?;
        match seq {
            Some(s) if apply(tx, now, s, from, to, &Changes::default())? => Ok(Some(s)),
            _ => Ok(None),
        }
    })?;
    match seq {
        Some(s) => get_by_seq(db, s),
        None => Ok(None),
    }
}

/// What a cancel request did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelOutcome {
    /// It was waiting: cancelled at once.
    Cancelled(State),
    /// A worker holds it: marked, the worker stops it.
    Requested(State),
    /// Already final.
    Final(State),
}

/// Cancels experiment `seq` (waiting: at once; being worked on: marked).
pub fn request_cancel(
    db: &Db,
    clock: &dyn Clock,
    seq: i64,
    by: &str,
) -> Result<CancelOutcome, ServeError> {
    let now = clock.now().0;
    let reason = format!("cancelled by {by}");
    db.transaction(|tx| {
        let state: String =
            tx.query_row("SELECT state FROM experiments WHERE seq = ?1", [seq], |r| r.get(0))?;
        let state: State = state.parse().unwrap_or(State::Failed);
        let changes = Changes {
            reason: Some(reason.clone()),
            ..Changes::default()
        };
        Ok(match state {
            s if s.is_final() => CancelOutcome::Final(s),
            s if s.is_working() => {
                tx.execute(
                    "UPDATE experiments SET cancel_requested = 1, reason = ?1, updated_ms = ?2 WHERE seq = ?3",
                    params![reason, now, seq],
                )?;
                CancelOutcome::Requested(s)
            }
            s => {
                apply(tx, now, seq, s, State::Cancelled, &changes)?;
                CancelOutcome::Cancelled(s)
            }
        })
    })
}

/// After a crash or a stop: puts back every experiment a worker held
/// (verifying: to verify again; running: queued at its place, or failed
/// after `max_attempts` runs; a cancel asked for: cancelled). Returns the
/// transitions made as (seq, from, to).
pub fn recover(
    db: &Db,
    clock: &dyn Clock,
    max_attempts: u32,
    why: &str,
) -> Result<Vec<(i64, State, State)>, ServeError> {
    let now = clock.now().0;
    db.transaction(|tx| {
        let mut st = tx.prepare(
            "SELECT seq, state, attempts, cancel_requested FROM experiments WHERE state IN ('verifying', 'running') ORDER BY seq",
        )?;
        let held: Vec<(i64, String, u32, bool)> = st
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))?
            .collect::<rusqlite::Result<_>>()?;
        drop(st);
        let mut done = Vec::new();
        for (seq, state, attempts, cancel) in held {
            let from: State = state.parse().unwrap_or(State::Running);
            let (to, reason) = if cancel {
                (State::Cancelled, "cancelled (the server stopped while stopping it)".to_string())
            } else if from == State::Verifying {
                (State::Submitted, format!("{why} during its verification; verifying again"))
            } else if attempts >= max_attempts {
                (
                    State::Failed,
                    format!("{why} during its run; interrupted {attempts} times (the limit is {max_attempts})"),
                )
            } else {
                (State::Queued, format!("{why} during its run (attempt {attempts}); queued again at its place"))
            };
            let changes = Changes {
                reason: Some(reason),
                ..Changes::default()
            };
            if apply(tx, now, seq, from, to, &changes)? {
                done.push((seq, from, to));
            }
        }
        Ok(done)
    })
}

#[cfg(test)]
mod tests;
