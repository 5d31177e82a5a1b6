//! The `rps` package the twin ships (`twin/python/rps`, embedded at build
//! time), written out once per content into a cache folder that scripts
//! get on their `PYTHONPATH`.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// `(path under twin/python, bytes)` of every file of the package.
pub const FILES: &[(&str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/package.rs"));

/// SHA-256 of the package (paths and contents), in hex.
#[must_use]
pub fn digest() -> String {
    let mut h = Sha256::new();
    for (path, bytes) in FILES {
        h.update(path.as_bytes());
        h.update([0]);
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    }
    h.finalize()
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The folder to put on `PYTHONPATH`: `$TWIN_RPS_PATH` if set (a checkout's
/// `twin/python`, for working on the package), else the embedded package
/// written under `cache` (once per content: `cache/rps-<digest>/`).
pub fn install(cache: &Path) -> std::io::Result<PathBuf> {
    if let Some(p) = std::env::var_os("TWIN_RPS_PATH") {
        return Ok(PathBuf::from(p));
    }
    let dir = cache.join(format!("rps-{}", digest()));
    if dir.join("rps/__init__.py").is_file() {
        return Ok(dir);
    }
    // Written beside and renamed into place: concurrent runs never see a
    // half-written package.
    std::fs::create_dir_all(cache)?;
    let tmp = tempfile::Builder::new().prefix(".rps-").tempdir_in(cache)?;
    for (path, bytes) in FILES {
        let to = tmp.path().join(path);
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(to, bytes)?;
    }
    let tmp = tmp.keep();
    if std::fs::rename(&tmp, &dir).is_err() {
        // Another run got there first.
        let _ = std::fs::remove_dir_all(&tmp);
    }
    Ok(dir)
}
