//! The blob store: uploads and results on disk, one folder per experiment.
//!
//! ```text
//! <data>/staging/<random>/           an upload being received (moved or removed)
//! <data>/experiments/<id>/
//!     settings.json                  the settings as validated
//!     upload/                        the main file and the extra files, as named
//!     world.toml                     the world a script runs in (barriers off)
//!     verification/                  verification.json (the Monte Carlo result),
//!                                    verdict.json (the service's decision), verify.log
//!     result/                        summary.json, log.txt, data/, run.mcap, run.rrd,
//!                                    run.mp4, figure.png, run.log
//!     work/                          attempts in progress (verify-N/, run-N/), moved
//!                                    into place when complete, removed on restart
//! <data>/archives/                   zips being sent (unlinked once open)
//! ```
//!
//! Names from users never become paths by themselves: an upload's name must
//! be a plain file name ([`safe_name`]), and a download names a file the
//! store lists ([`BlobStore::files`]), never a path joined as given.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::ServeError;

/// The parts of an experiment's folder users may download.
pub const PARTS: [&str; 3] = ["upload", "verification", "result"];

/// Why a file name is refused (`None`: it is fine).
#[must_use]
pub fn name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("is empty")
    } else if name.len() > 128 {
        Some("is longer than 128 bytes")
    } else if name.contains(['/', '\\']) || name == ".." {
        Some("has a folder in it (only plain file names are accepted)")
    } else if name.starts_with('.') {
        Some("starts with '.'")
    } else if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-' | '+'))
    {
        Some("has characters other than letters, digits, '.', '_', '-' and '+'")
    } else {
        None
    }
}

/// `name` if it is a plain file name safe to store.
pub fn safe_name(name: &str) -> Result<&str, String> {
    match name_problem(name) {
        None => Ok(name),
        Some(p) => Err(format!("the file name {name:?} {p}")),
    }
}

/// One downloadable file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FileEntry {
    /// Path in the experiment's folder, `/`-separated (`result/run.mp4`).
    pub path: String,
    pub bytes: u64,
}

#[derive(Debug, Clone)]
pub struct BlobStore {
    root: PathBuf,
}

impl BlobStore {
    /// The store in `data_dir` (folders created).
    pub fn open(data_dir: &Path) -> Result<Self, ServeError> {
        let s = Self {
            root: data_dir.to_path_buf(),
        };
        for d in [s.staging_root(), s.experiments_root(), s.archives_root()] {
            fs::create_dir_all(&d).map_err(|e| ServeError::io(&d, e))?;
        }
        Ok(s)
    }

    fn staging_root(&self) -> PathBuf {
        self.root.join("staging")
    }

    fn experiments_root(&self) -> PathBuf {
        self.root.join("experiments")
    }

    pub fn archives_root(&self) -> PathBuf {
        self.root.join("archives")
    }

    /// The folder of experiment `id` (a random hex id made by the service).
    #[must_use]
    pub fn dir(&self, id: &str) -> PathBuf {
        debug_assert!(id.chars().all(|c| c.is_ascii_hexdigit()));
        self.experiments_root().join(id)
    }

    /// A fresh staging folder for an upload.
    pub fn stage(&self) -> Result<Staged, ServeError> {
        let dir = self.staging_root().join(crate::users::random_id(12));
        fs::create_dir(&dir).map_err(|e| ServeError::io(&dir, e))?;
        Ok(Staged { dir: Some(dir) })
    }

    /// Moves a validated upload into experiment `id`'s folder, with its
    /// settings; the experiment's row is written after this.
    pub fn commit_upload(
        &self,
        staged: Staged,
        id: &str,
        settings_json: &str,
    ) -> Result<(), ServeError> {
        let dir = self.dir(id);
        fs::create_dir_all(&dir).map_err(|e| ServeError::io(&dir, e))?;
        let from = staged.keep();
        let to = dir.join("upload");
        fs::rename(&from, &to).map_err(|e| ServeError::io(&to, e))?;
        write_atomic(&dir.join("settings.json"), settings_json.as_bytes())
    }

    /// A fresh folder for an attempt (`verify-N`, `run-N`) of `id`.
    pub fn attempt(&self, id: &str, name: &str) -> Result<PathBuf, ServeError> {
        let dir = self.dir(id).join("work").join(name);
        if dir.exists() {
            fs::remove_dir_all(&dir).map_err(|e| ServeError::io(&dir, e))?;
        }
        fs::create_dir_all(&dir).map_err(|e| ServeError::io(&dir, e))?;
        Ok(dir)
    }

    /// Moves a complete attempt into place as `part` (`verification`,
    /// `result`), replacing a previous one: readers see the old whole or the
    /// new whole, never half of one.
    pub fn publish(&self, id: &str, attempt: &Path, part: &str) -> Result<(), ServeError> {
        let dir = self.dir(id);
        let target = dir.join(part);
        if target.exists() {
            let old = dir
                .join("work")
                .join(format!("old-{part}-{}", crate::users::random_id(4)));
            fs::rename(&target, &old).map_err(|e| ServeError::io(&target, e))?;
            let _ = fs::remove_dir_all(&old);
        }
        fs::rename(attempt, &target).map_err(|e| ServeError::io(&target, e))
    }

    /// Removes what a crash may have left: staging folders, attempts in
    /// progress, and experiment folders the database does not know
    /// (`known(id)` says which it does).
    pub fn sweep(&self, known: &dyn Fn(&str) -> bool) -> Result<usize, ServeError> {
        let mut removed = 0;
        for root in [self.staging_root(), self.archives_root()] {
            for e in read_dir(&root)? {
                let _ = remove_any(&e.path());
                removed += 1;
            }
        }
        for e in read_dir(&self.experiments_root())? {
            let name = e.file_name().to_string_lossy().into_owned();
            if !known(&name) {
                let _ = fs::remove_dir_all(e.path());
                removed += 1;
                continue;
            }
            let work = e.path().join("work");
            if work.exists() {
                let _ = fs::remove_dir_all(&work);
                removed += 1;
            }
        }
        Ok(removed)
    }

    /// Every downloadable file of `id`, sorted: `settings.json` and the
    /// files under [`PARTS`] (plain files only; links are not followed).
    pub fn files(&self, id: &str) -> Vec<FileEntry> {
        let dir = self.dir(id);
        let mut out = Vec::new();
        if let Ok(m) = fs::symlink_metadata(dir.join("settings.json"))
            && m.is_file()
        {
            out.push(FileEntry {
                path: "settings.json".into(),
                bytes: m.len(),
            });
        }
        for part in PARTS {
            walk(&dir.join(part), part, &mut out, 0);
        }
        out.sort_by(|a, b| a.path.cmp(&b.path));
        out
    }

    /// The file of `id` at `path` if the store lists it.
    #[must_use]
    pub fn file(&self, id: &str, path: &str) -> Option<(PathBuf, FileEntry)> {
        let entry = self.files(id).into_iter().find(|f| f.path == path)?;
        let mut p = self.dir(id);
        p.extend(entry.path.split('/'));
        Some((p, entry))
    }

    /// Writes a zip of every file of `id` (under the folder `<id>/`) to a
    /// new file in the archives folder and returns its path.
    pub fn archive(&self, id: &str) -> Result<PathBuf, ServeError> {
        let path = self
            .archives_root()
            .join(format!("{id}-{}.zip", crate::users::random_id(6)));
        let out = fs::File::create(&path).map_err(|e| ServeError::io(&path, e))?;
        let mut zip = zip::ZipWriter::new(io::BufWriter::new(out));
        let dir = self.dir(id);
        let io_err = |e: zip::result::ZipError| ServeError::io(&path, io::Error::other(e));
        for f in self.files(id) {
            // Video and logs are compressed already; text is not.
            let method = if f.path.ends_with(".mp4") || f.path.ends_with(".mcap") {
                zip::CompressionMethod::Stored
            } else {
                zip::CompressionMethod::Deflated
            };
            let options = zip::write::SimpleFileOptions::default()
                .compression_method(method)
                .large_file(f.bytes >= u64::from(u32::MAX));
            zip.start_file(format!("{id}/{}", f.path), options)
                .map_err(io_err)?;
            let mut src = dir.clone();
            src.extend(f.path.split('/'));
            let mut input = fs::File::open(&src).map_err(|e| ServeError::io(&src, e))?;
            io::copy(&mut input, &mut zip).map_err(|e| ServeError::io(&src, e))?;
        }
        let mut w = zip.finish().map_err(io_err)?;
        w.flush().map_err(|e| ServeError::io(&path, e))?;
        Ok(path)
    }
}

fn read_dir(dir: &Path) -> Result<Vec<fs::DirEntry>, ServeError> {
    match fs::read_dir(dir) {
        Ok(rd) => Ok(rd.flatten().collect()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(ServeError::io(dir, e)),
    }
}

fn remove_any(p: &Path) -> io::Result<()> {
    if fs::symlink_metadata(p)?.is_dir() {
        fs::remove_dir_all(p)
    } else {
        fs::remove_file(p)
    }
}

fn walk(dir: &Path, prefix: &str, out: &mut Vec<FileEntry>, depth: usize) {
    let Ok(rd) = fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let Ok(name) = e.file_name().into_string() else {
            continue;
        };
        let Ok(m) = e.path().symlink_metadata() else {
            continue;
        };
        let path = format!("{prefix}/{name}");
        if m.is_file() {
            out.push(FileEntry {
                path,
                bytes: m.len(),
            });
        } else if m.is_dir() && depth < 8 {
            walk(&e.path(), &path, out, depth + 1);
        }
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ServeError> {
    let tmp = path.with_extension("tmp");
    let mut f = fs::File::create(&tmp).map_err(|e| ServeError::io(&tmp, e))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .map_err(|e| ServeError::io(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| ServeError::io(path, e))
}

/// An upload's staging folder; removed when dropped unless committed.
pub struct Staged {
    dir: Option<PathBuf>,
}

impl Staged {
    #[must_use]
    pub fn path(&self) -> &Path {
        self.dir.as_deref().expect("not committed yet")
    }

    fn keep(mut self) -> PathBuf {
        self.dir.take().expect("not committed yet")
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if let Some(d) = self.dir.take() {
            let _ = fs::remove_dir_all(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_could_leave_the_folder_are_refused() {
        for bad in [
            "../x.py",
            "..",
            "a/b.py",
            "a\\b.py",
            "/etc/passwd",
            ".hidden",
            "",
            "x\0.py",
            "é.py",
            "a b.py",
        ] {
            assert!(safe_name(bad).is_err(), "{bad:?}");
        }
        for good in ["main.py", "GTLogo.png", "data_1.csv", "a-b+c.txt", "x..y"] {
            assert_eq!(safe_name(good), Ok(good));
        }
        assert!(safe_name(&"a".repeat(129)).is_err());
    }

    #[test]
    fn uploads_publish_list_and_sweep() {
        let root = std::env::temp_dir().join(format!("twin-serve-blobs-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let store = BlobStore::open(&root).unwrap();
        // A dropped staging folder leaves nothing.
        let s = store.stage().unwrap();
        let p = s.path().to_path_buf();
        drop(s);
        assert!(!p.exists());
        let s = store.stage().unwrap();
        fs::write(s.path().join("main.py"), "print(1)").unwrap();
        store.commit_upload(s, "ab12", "{}").unwrap();
        let a = store.attempt("ab12", "run-1").unwrap();
        fs::create_dir_all(a.join("data")).unwrap();
        fs::write(a.join("data/x.npy"), "xx").unwrap();
        store.publish("ab12", &a, "result").unwrap();
        // A second attempt replaces the first whole.
        let b = store.attempt("ab12", "run-2").unwrap();
        fs::write(b.join("summary.json"), "{}").unwrap();
        store.publish("ab12", &b, "result").unwrap();
        let paths: Vec<String> = store.files("ab12").into_iter().map(|f| f.path).collect();
        assert_eq!(
            paths,
            ["result/summary.json", "settings.json", "upload/main.py"]
        );
        assert!(store.file("ab12", "upload/main.py").is_some());
        assert!(store.file("ab12", "upload/../settings.json").is_none());
        assert!(store.file("ab12", "work/run-2").is_none());
        // The archive holds every listed file.
        let zip_path = store.archive("ab12").unwrap();
        let z = zip::ZipArchive::new(fs::File::open(&zip_path).unwrap()).unwrap();
        let mut names: Vec<String> = z.file_names().map(|n| n.unwrap().into_owned()).collect();
        names.sort_unstable();
        assert_eq!(
            names,
            [
                "ab12/result/summary.json",
                "ab12/settings.json",
                "ab12/upload/main.py"
            ]
        );
        // A crash's leftovers go; known experiments stay.
        fs::create_dir_all(store.dir("ffff")).unwrap();
        store.attempt("ab12", "run-3").unwrap();
        store.sweep(&|id| id == "ab12").unwrap();
        assert!(!store.dir("ffff").exists());
        assert!(!store.dir("ab12").join("work").exists());
        assert!(store.dir("ab12").join("result/summary.json").exists());
        assert!(
            fs::read_dir(store.archives_root())
                .unwrap()
                .next()
                .is_none()
        );
    }
}
