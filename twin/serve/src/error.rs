//! The library's errors (the HTTP layer's are in `http::error`).

use std::path::PathBuf;

/// What can go wrong starting or running the service.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("configuration: {0}")]
    Config(String),
    #[error("database: {0}")]
    Db(#[from] rusqlite::Error),
    #[error("the database at {path} is damaged: {detail}")]
    Integrity { path: PathBuf, detail: String },
    #[error(
        "the database at {path} has schema version {found}; this twin knows up to {known} (a newer twin wrote it)"
    )]
    SchemaTooNew {
        path: PathBuf,
        found: i64,
        known: i64,
    },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("no user named {0:?}")]
    NoSuchUser(String),
    #[error("a user named {0:?} exists already")]
    UserExists(String),
    #[error("user names are 1 to 64 letters, digits, '.', '_' or '-', not {0:?}")]
    BadUserName(String),
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        addr: std::net::SocketAddr,
        #[source]
        source: std::io::Error,
    },
}

impl ServeError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
