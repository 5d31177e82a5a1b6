//! The embedded database: one SQLite file in the data folder, opened in WAL
//! mode (a killed process loses no committed transaction and leaves no
//! damage), its schema migrated on open.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rusqlite::Connection;

use crate::error::ServeError;

/// The schema, one migration per version (`PRAGMA user_version`); a
/// migration is applied once, in its own transaction. Append only.
const MIGRATIONS: &[&str] = &[
    // 1: users, experiments, their transitions.
    "CREATE TABLE users (
        id INTEGER PRIMARY KEY,
        name TEXT NOT NULL UNIQUE,
        role TEXT NOT NULL CHECK (role IN ('user', 'admin')),
        token_id TEXT NOT NULL UNIQUE,
        token_hash TEXT NOT NULL,
        created_ms INTEGER NOT NULL
    );
    CREATE TABLE experiments (
        seq INTEGER PRIMARY KEY AUTOINCREMENT,
        id TEXT NOT NULL UNIQUE,
        user_id INTEGER NOT NULL REFERENCES users(id),
        kind TEXT NOT NULL CHECK (kind IN ('script', 'scene')),
        name TEXT NOT NULL,
        settings TEXT NOT NULL,
        state TEXT NOT NULL,
        reason TEXT,
        queue_seq INTEGER,
        attempts INTEGER NOT NULL DEFAULT 0,
        cancel_requested INTEGER NOT NULL DEFAULT 0,
        verdict TEXT,
        outcome TEXT,
        submitted_ms INTEGER NOT NULL,
        updated_ms INTEGER NOT NULL
    );
    CREATE INDEX experiments_by_user ON experiments (user_id, seq);
    CREATE INDEX experiments_by_state ON experiments (state, seq);
    CREATE TABLE transitions (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        experiment_seq INTEGER NOT NULL REFERENCES experiments(seq),
        from_state TEXT,
        to_state TEXT NOT NULL,
        at_ms INTEGER NOT NULL,
        reason TEXT
    );
    CREATE INDEX transitions_by_experiment ON transitions (experiment_seq, id);",
];

/// The schema version this build writes.
pub const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// The database's file name in the data folder.
pub const FILE_NAME: &str = "twin-serve.sqlite";

/// A shared handle on the database (one connection; SQLite serializes
/// writers anyway, and every statement here takes well under a millisecond).
#[derive(Clone)]
pub struct Db {
    conn: Arc<Mutex<Connection>>,
    path: PathBuf,
}

impl Db {
    /// Opens (creating if needed) the database of `data_dir`, checks it
    /// and migrates its schema.
    pub fn open(data_dir: &Path) -> Result<Self, ServeError> {
        std::fs::create_dir_all(data_dir).map_err(|e| ServeError::io(data_dir, e))?;
        let path = data_dir.join(FILE_NAME);
        let mut conn = Connection::open(&path)?;
        conn.busy_timeout(std::time::Duration::from_secs(10))?;
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.pragma_update(None, "foreign_keys", "ON")?;
        let check: String = conn.query_row("PRAGMA quick_check", [], |r| r.get(0))?;
        if check != "ok" {
            return Err(ServeError::Integrity {
                path,
                detail: check,
            });
        }
        migrate(&mut conn, &path)?;
        Ok(Self {
            conn: Arc::new(Mutex::new(conn)),
            path,
        })
    }

    /// The database file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Runs `f` on the connection (blocking: call it off the async runtime
    /// or for quick statements only).
    pub fn with<T>(
        &self,
        f: impl FnOnce(&mut Connection) -> rusqlite::Result<T>,
    ) -> Result<T, ServeError> {
        let mut conn = self.conn.lock().unwrap_or_else(|p| p.into_inner());
        Ok(f(&mut conn)?)
    }

    /// Runs `f` in a transaction, committed when it returns `Ok`.
    pub fn transaction<T>(
        &self,
        f: impl FnOnce(&rusqlite::Transaction<'_>) -> rusqlite::Result<T>,
    ) -> Result<T, ServeError> {
        self.with(|conn| {
            let tx = conn.transaction()?;
            let out = f(&tx)?;
            tx.commit()?;
            Ok(out)
        })
    }

    /// `PRAGMA integrity_check`'s answer (`"ok"` when sound).
    pub fn integrity_check(&self) -> Result<String, ServeError> {
        self.with(|c| c.query_row("PRAGMA integrity_check", [], |r| r.get(0)))
    }
}

fn migrate(conn: &mut Connection, path: &Path) -> Result<(), ServeError> {
    let found: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    if found > SCHEMA_VERSION {
        return Err(ServeError::SchemaTooNew {
            path: path.to_path_buf(),
            found,
            known: SCHEMA_VERSION,
        });
    }
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(found as usize) {
        let tx = conn.transaction()?;
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", i as i64 + 1)?;
        tx.commit()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("twin-serve-db-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn opens_migrates_once_and_reopens() {
        let dir = temp("reopen");
        let db = Db::open(&dir).unwrap();
        let v: i64 = db
            .with(|c| c.query_row("PRAGMA user_version", [], |r| r.get(0)))
            .unwrap();
        assert_eq!(v, SCHEMA_VERSION);
        assert_eq!(db.integrity_check().unwrap(), "ok");
        drop(db);
        let db = Db::open(&dir).unwrap();
        let mode: String = db
            .with(|c| c.query_row("PRAGMA journal_mode", [], |r| r.get(0)))
            .unwrap();
        assert_eq!(mode, "wal");
    }

    #[test]
    fn a_newer_schema_is_refused() {
        let dir = temp("newer");
        drop(Db::open(&dir).unwrap());
        let c = Connection::open(dir.join(FILE_NAME)).unwrap();
        c.pragma_update(None, "user_version", SCHEMA_VERSION + 1)
            .unwrap();
        drop(c);
        let Err(e) = Db::open(&dir) else {
            panic!("opened a newer schema")
        };
        assert!(matches!(e, ServeError::SchemaTooNew { .. }), "{e}");
    }
}
