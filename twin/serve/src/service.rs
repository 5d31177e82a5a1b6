//! The service's shared state (database, blob store, clock, events, limits)
//! and the one place state changes are made and announced.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use serde::Serialize;
use tokio::sync::broadcast;

use crate::blobs::BlobStore;
use crate::clock::Clock;
use crate::config::Config;
use crate::db::Db;
use crate::error::ServeError;
use crate::experiments::{self, Changes, Experiment};
use crate::ratelimit::RateLimiter;
use crate::state::State;
use crate::users::Authenticator;

/// A state change, as the event stream sends it.
#[derive(Debug, Clone, Serialize)]
pub struct Event {
    pub id: String,
    #[serde(skip)]
    pub user_id: i64,
    pub state: State,
    /// RFC 3339.
    pub at: String,
    pub reason: Option<String>,
}

/// Wakes idle workers when there is work (they also look every second).
#[derive(Default)]
pub struct Doorbell {
    rung: Mutex<u64>,
    cv: Condvar,
}

impl Doorbell {
    pub fn ring(&self) {
        *self.rung.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        self.cv.notify_all();
    }

    /// Waits for a ring or `timeout`.
    pub fn wait(&self, timeout: Duration) {
        let g = self.rung.lock().unwrap_or_else(|p| p.into_inner());
        let seen = *g;
        let _ = self
            .cv
            .wait_timeout_while(g, timeout, |n| *n == seen)
            .unwrap_or_else(|p| p.into_inner());
    }
}

pub struct Service {
    pub config: Config,
    pub db: Db,
    pub blobs: BlobStore,
    pub clock: Arc<dyn Clock>,
    pub events: broadcast::Sender<Event>,
    pub doorbell: Doorbell,
    pub auth: Authenticator,
    pub rate: RateLimiter,
    /// The interpreter scripts are checked and run with.
    pub python: PathBuf,
    /// `TWIN_CACHE_DIR` of the workers' processes: certificates, the rps
    /// package, matplotlib's cache.
    pub cache_dir: PathBuf,
    stopping: AtomicBool,
    shutdown: tokio::sync::watch::Sender<bool>,
}

impl Service {
    /// Opens the data folder: the database (migrated), the blob store; puts
    /// back what a previous process left mid-way (`why` says what happened
    /// to it) and sweeps its leftovers.
    pub fn open(config: Config, clock: Arc<dyn Clock>) -> Result<Arc<Self>, ServeError> {
        let db = Db::open(&config.data_dir)?;
        let blobs = BlobStore::open(&config.data_dir)?;
        let cache_dir = config.data_dir.join("cache");
        std::fs::create_dir_all(&cache_dir).map_err(|e| ServeError::io(&cache_dir, e))?;
        let python = python_for(&config);
        let rate = RateLimiter::new(
            Arc::clone(&clock),
            config.limits.submissions_per_minute,
            config.limits.submission_burst,
        );
        let svc = Arc::new(Self {
            config,
            db,
            blobs,
            clock,
            events: broadcast::channel(1024).0,
            doorbell: Doorbell::default(),
            auth: Authenticator::default(),
            rate,
            python,
            cache_dir,
            stopping: AtomicBool::new(false),
            shutdown: tokio::sync::watch::channel(false).0,
        });
        let moved = experiments::recover(
            &svc.db,
            svc.clock.as_ref(),
            svc.config.max_attempts,
            "the server stopped",
        )?;
        for (seq, from, to) in &moved {
            if let Some(e) = experiments::get_by_seq(&svc.db, *seq)? {
                eprintln!(
                    "twin serve: experiment {} was {from} when the server stopped: now {to}",
                    e.id
                );
            }
        }
        let db = svc.db.clone();
        svc.blobs
            .sweep(&|id| experiments::get(&db, id).is_ok_and(|e| e.is_some()))?;
        Ok(svc)
    }

    /// Moves `e` from `from` to `to` (if it still is in `from`) and tells
    /// the event stream and the workers.
    pub fn transition(
        &self,
        e: &Experiment,
        from: State,
        to: State,
        changes: &Changes,
    ) -> Result<bool, ServeError> {
        let moved =
            experiments::transition(&self.db, self.clock.as_ref(), e.seq, from, to, changes)?;
        if moved {
            self.announce(e, to, changes.reason.clone());
        }
        Ok(moved)
    }

    /// Tells the event stream that `e` is now in `state`, and wakes the
    /// workers when there is something for them.
    pub fn announce(&self, e: &Experiment, state: State, reason: Option<String>) {
        let _ = self.events.send(Event {
            id: e.id.clone(),
            user_id: e.user_id,
            state,
            at: self.clock.now().rfc3339(),
            reason,
        });
        if matches!(state, State::Submitted | State::Queued) {
            self.doorbell.ring();
        }
    }

    /// Asks the workers to stop (they put back what they hold).
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        self.shutdown.send_replace(true);
        self.doorbell.ring();
    }

    /// Turns true when the service stops (event streams end on it).
    #[must_use]
    pub fn shutdown_signal(&self) -> tokio::sync::watch::Receiver<bool> {
        self.shutdown.subscribe()
    }

    #[must_use]
    pub fn is_stopping(&self) -> bool {
        self.stopping.load(Ordering::SeqCst)
    }
}

/// The interpreter: the config's, else `$TWIN_PYTHON`, else the venv next
/// to the twin binary (`target/pyenv` for `target/release/twin`), else
/// `python3` (the twin's own order).
fn python_for(config: &Config) -> PathBuf {
    if let Some(p) = &config.python {
        return p.clone();
    }
    if let Some(p) = std::env::var_os("TWIN_PYTHON") {
        return PathBuf::from(p);
    }
    if let Some(target) = config.twin_bin.parent().and_then(|p| p.parent()) {
        let venv = target.join("pyenv/bin/python");
        if venv.is_file() {
            return venv;
        }
    }
    PathBuf::from("python3")
}
