//! Verifications made in shards and their merge.
//!
//! Shard `K` of `N` of a verification of `R` runs makes the runs
//! [`shard_runs(R, K, N)`](super::shard_runs), with the same seeds as the
//! whole verification, and keeps one [`RunRow`] per run in a
//! [`ShardFile`] (`shard-K-of-N.json`). [`merge`] reads every shard of a
//! verification, refuses missing, duplicate or mismatched ones (other
//! content, seed, run count, shard count, twin version or barriers) and
//! aggregates the runs in index order: the [`Verification`] one machine
//! would have made, bit for bit.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Basis, RunRow, Verification, aggregate_rows, shard_runs};

/// Format tag of a shard file.
pub const FORMAT: &str = "twin.verify-shard/1";

/// The twin version that makes shard files (the workspace's).
pub const TWIN_VERSION: &str = env!("CARGO_PKG_VERSION");

/// `K/N`: shard `K` (from 0) of `N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    pub k: usize,
    pub n: usize,
}

impl std::str::FromStr for ShardSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("expected K/N (shard K of N, K from 0), not `{s}`"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("`{k}` is not a shard number"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{n}` is not a number of shards"))?;
        if n == 0 || k >= n {
            return Err(format!("shard {k} of {n}: K must be in 0..{n}"));
        }
        Ok(Self { k, n })
    }
}

/// Why shards cannot be read or merged.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} is not a shard file: {message}", path.display())]
    Malformed { path: PathBuf, message: String },
    /// A shard that does not belong with the others (or with what was
    /// expected of it).
    #[error("{} does not belong with {with}: its {what} is {theirs}, not {ours}", path.display())]
    Mismatch {
        path: PathBuf,
        with: String,
        what: &'static str,
        theirs: String,
        ours: String,
    },
    /// Missing, duplicate or misnumbered shards.
    #[error("{0}")]
    Incomplete(String),
}

/// One shard's runs, as written to `shard-K-of-N.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardFile {
    pub format: String,
    pub twin_version: String,
    /// Runs of the whole verification.
    pub runs: usize,
    /// `[K, N]`.
    pub shard: [usize; 2],
    pub barriers: bool,
    pub basis: Basis,
    /// This shard's runs, in index order.
    pub rows: Vec<RunRow>,
}

/// What a shard must be to belong to a verification: its content, seed,
/// size and settings (everything but the rows).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardIdentity {
    /// SHA-256 of the scene or experiment.
    pub content_hash: String,
    pub seed: u64,
    pub runs: usize,
    /// `N`.
    pub shards: usize,
    pub barriers: bool,
}

impl ShardFile {
    /// A shard of this twin version.
    #[must_use]
    pub fn new(
        basis: Basis,
        rows: Vec<RunRow>,
        runs: usize,
        spec: ShardSpec,
        barriers: bool,
    ) -> Self {
        Self {
            format: FORMAT.to_string(),
            twin_version: TWIN_VERSION.to_string(),
            runs,
            shard: [spec.k, spec.n],
            barriers,
            basis,
            rows,
        }
    }

    /// The file name of shard `spec`.
    #[must_use]
    pub fn name(spec: ShardSpec) -> String {
        format!("shard-{}-of-{}.json", spec.k, spec.n)
    }

    /// Writes the shard into `dir` (created as needed) and returns its
    /// path. The file appears whole or not at all (written next to it,
    /// then renamed), so whoever watches the folder never reads half a
    /// shard.
    pub fn write(&self, dir: &Path) -> std::io::Result<PathBuf> {
        let name = Self::name(ShardSpec {
            k: self.shard[0],
            n: self.shard[1],
        });
        std::fs::create_dir_all(dir)?;
        let path = dir.join(&name);
        let partial = dir.join(format!(".{name}.partial-{}", std::process::id()));
        let json = serde_json::to_string_pretty(self).expect("shards serialize");
        std::fs::write(&partial, json)?;
        std::fs::rename(&partial, &path)?;
        Ok(path)
    }

    /// Reads a shard file.
    pub fn read(path: &Path) -> Result<Self, ShardError> {
        let text = std::fs::read_to_string(path).map_err(|source| ShardError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let shard: Self = serde_json::from_str(&text).map_err(|e| ShardError::Malformed {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if shard.format != FORMAT {
            return Err(ShardError::Malformed {
                path: path.to_path_buf(),
                message: format!("format {} is not {FORMAT}", shard.format),
            });
        }
        Ok(shard)
    }

    /// Whether the shard is shard `k` of the verification `want` of this
    /// twin version, holding the runs it should: `Err` names the first
    /// difference.
    pub fn check(&self, path: &Path, k: usize, want: &ShardIdentity) -> Result<(), ShardError> {
        let mismatch = |what: &'static str, theirs: String, ours: String| ShardError::Mismatch {
            path: path.to_path_buf(),
            with: "the verification asked for".to_string(),
            what,
            theirs,
            ours,
        };
        if self.basis.content_hash != want.content_hash {
            return Err(mismatch(
                "content (scene or script hash)",
                self.basis.content_hash.clone(),
                want.content_hash.clone(),
            ));
        }
        if self.basis.seed != want.seed {
            return Err(mismatch(
                "seed",
                self.basis.seed.to_string(),
                want.seed.to_string(),
            ));
        }
        if self.runs != want.runs {
            return Err(mismatch(
                "run count",
                self.runs.to_string(),
                want.runs.to_string(),
            ));
        }
        if self.shard != [k, want.shards] {
            return Err(mismatch(
                "shard",
                format!("{}/{}", self.shard[0], self.shard[1]),
                format!("{k}/{}", want.shards),
            ));
        }
        if self.barriers != want.barriers {
            return Err(mismatch(
                "barriers setting",
                self.barriers.to_string(),
                want.barriers.to_string(),
            ));
        }
        if self.twin_version != TWIN_VERSION {
            return Err(mismatch(
                "twin version",
                self.twin_version.clone(),
                TWIN_VERSION.to_string(),
            ));
        }
        self.check_rows(path)
    }

    /// Whether the shard holds exactly the runs of its number.
    fn check_rows(&self, path: &Path) -> Result<(), ShardError> {
        let [k, n] = self.shard;
        let want = shard_runs(self.runs, k, n);
        if self.rows.iter().map(|r| r.run).ne(want.clone()) {
            return Err(ShardError::Incomplete(format!(
                "{}: shard {k} of {n} should hold runs {}..{} but holds {} runs",
                path.display(),
                want.start,
                want.end,
                self.rows.len()
            )));
        }
        Ok(())
    }
}

/// The shard files in `paths` (folders are searched for
/// `shard-*-of-*.json`), sorted within each folder.
pub fn shard_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, ShardError> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let entries = std::fs::read_dir(p).map_err(|source| ShardError::Io {
                path: p.clone(),
                source,
            })?;
            let mut found: Vec<PathBuf> = entries
                .flatten()
                .map(|e| e.path())
                .filter(|f| {
                    f.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".json"))
                })
                .collect();
            found.sort();
            out.extend(found);
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            return Err(ShardError::Io {
                path: p.clone(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or folder"),
            });
        }
    }
    if out.is_empty() {
        return Err(ShardError::Incomplete(
            "no shard files (shard-K-of-N.json) in the folders given".to_string(),
        ));
    }
    Ok(out)
}

/// Reads and checks the shards in `paths` (files, or folders of them) and
/// aggregates their runs: the verification one machine would have made.
pub fn merge(paths: &[PathBuf]) -> Result<Verification, ShardError> {
    let mut shards = Vec::new();
    for f in shard_files(paths)? {
        let s = ShardFile::read(&f)?;
        shards.push((f, s));
    }
    merge_shards(&shards)
}

/// Checks shards already read (with the paths they came from, for the
/// errors) and aggregates their runs.
pub fn merge_shards(shards: &[(PathBuf, ShardFile)]) -> Result<Verification, ShardError> {
    let Some((first_path, first)) = shards.first() else {
        return Err(ShardError::Incomplete("no shards to merge".to_string()));
    };
    let n = first.shard[1];
    let mismatch =
        |path: &Path, what: &'static str, theirs: String, ours: String| ShardError::Mismatch {
            path: path.to_path_buf(),
            with: first_path.display().to_string(),
            what,
            theirs,
            ours,
        };
    for (path, s) in &shards[1..] {
        if s.basis.content_hash != first.basis.content_hash {
            return Err(mismatch(
                path,
                "content (scene or script hash)",
                s.basis.content_hash.clone(),
                first.basis.content_hash.clone(),
            ));
        }
        if s.basis.seed != first.basis.seed {
            return Err(mismatch(
                path,
                "seed",
                s.basis.seed.to_string(),
                first.basis.seed.to_string(),
            ));
        }
        if s.runs != first.runs {
            return Err(mismatch(
                path,
                "run count",
                s.runs.to_string(),
                first.runs.to_string(),
            ));
        }
        if s.shard[1] != n {
            return Err(mismatch(
                path,
                "number of shards",
                s.shard[1].to_string(),
                n.to_string(),
            ));
        }
        if s.twin_version != first.twin_version {
            return Err(mismatch(
                path,
                "twin version",
                s.twin_version.clone(),
                first.twin_version.clone(),
            ));
        }
        if s.barriers != first.barriers {
            return Err(mismatch(
                path,
                "barriers setting",
                s.barriers.to_string(),
                first.barriers.to_string(),
            ));
        }
        if s.basis != first.basis {
            return Err(mismatch(
                path,
                "experiment (robots, thresholds or name)",
                s.basis.name.clone(),
                first.basis.name.clone(),
            ));
        }
    }
    let mut by_k: Vec<Option<&ShardFile>> = vec![None; n];
    for (path, s) in shards {
        let k = s.shard[0];
        if k >= n {
            return Err(ShardError::Incomplete(format!(
                "{}: shard {k} of {n} does not exist",
                path.display()
            )));
        }
        if by_k[k].is_some() {
            return Err(ShardError::Incomplete(format!(
                "shard {k} of {n} is given twice ({})",
                path.display()
            )));
        }
        s.check_rows(path)?;
        by_k[k] = Some(s);
    }
    let missing: Vec<String> = by_k
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(k, _)| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(ShardError::Incomplete(format!(
            "missing shard(s) {} of {n}: the merge needs every shard",
            missing.join(", ")
        )));
    }
    let rows: Vec<RunRow> = by_k
        .iter()
        .flatten()
        .flat_map(|s| s.rows.iter().cloned())
        .collect();
    Ok(aggregate_rows(&first.basis, first.barriers, &rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::checks::{ApiGeneration, CheckCounts};

    fn basis(hash: &str) -> Basis {
        Basis {
            name: "t".to_string(),
            content_hash: hash.to_string(),
            seed: 7,
            robot_ids: vec![crate::RobotId(0), crate::RobotId(1)],
            d_max_j: 2.0,
            robot_d_max_j: vec![1.0, 1.0],
            api: ApiGeneration::V2,
            dt_s: 1.0 / 30.0,
        }
    }

    fn row(run: usize) -> RunRow {
        let d = run as f64 * 0.01;
        RunRow {
            run,
            damage_j: d,
            safety_score: 1.0 - d / 2.0,
            robots: vec![[d, 1.0 - d], [0.0, 1.0]],
            checks: CheckCounts::default(),
            min_pair_distance_m: Some(0.5 - d),
        }
    }

    /// Shards of a verification of `runs` runs in `n` shards, `hash` content.
    fn shards(runs: usize, n: usize, hash: &str) -> Vec<(PathBuf, ShardFile)> {
        (0..n)
            .map(|k| {
                let rows = shard_runs(runs, k, n).map(row).collect();
                let spec = ShardSpec { k, n };
                let f = ShardFile::new(basis(hash), rows, runs, spec, false);
                (PathBuf::from(ShardFile::name(spec)), f)
            })
            .collect()
    }

    #[test]
    fn the_merge_of_every_shard_is_the_whole_verification() {
        let whole: Vec<RunRow> = (0..23).map(row).collect();
        let want = aggregate_rows(&basis("a"), false, &whole);
        let mut s = shards(23, 5, "a");
        assert_eq!(merge_shards(&s).unwrap(), want);
        // The order the shards come in does not matter.
        s.reverse();
        assert_eq!(merge_shards(&s).unwrap(), want);
    }

    #[test]
    fn missing_duplicate_and_foreign_shards_are_refused() {
        let s = shards(20, 4, "a");
        let e = merge_shards(&s[..3]).unwrap_err().to_string();
        assert!(e.contains("missing shard(s) 3 of 4"), "{e}");
        let mut twice = s.clone();
        twice.push(s[1].clone());
        assert!(
            merge_shards(&twice)
                .unwrap_err()
                .to_string()
                .contains("given twice")
        );
        let mut edited = s.clone();
        edited[2] = shards(20, 4, "b").swap_remove(2);
        let e = merge_shards(&edited).unwrap_err().to_string();
        assert!(
            e.contains("content (scene or script hash) is b, not a"),
            "{e}"
        );
        let mut short = s.clone();
        short[1].1.rows.pop();
        assert!(
            merge_shards(&short)
                .unwrap_err()
                .to_string()
                .contains("should hold runs 5..10")
        );
    }

    #[test]
    fn a_shard_is_checked_against_the_verification_asked_for() {
        let (path, f) = shards(20, 4, "a").swap_remove(1);
        let want = ShardIdentity {
            content_hash: "a".to_string(),
            seed: 7,
            runs: 20,
            shards: 4,
            barriers: false,
        };
        f.check(&path, 1, &want).unwrap();
        assert!(f.check(&path, 2, &want).is_err());
        let edited = ShardIdentity {
            content_hash: "b".to_string(),
            ..want.clone()
        };
        assert!(matches!(
            f.check(&path, 1, &edited),
            Err(ShardError::Mismatch {
                what: "content (scene or script hash)",
                ..
            })
        ));
        let barriers = ShardIdentity {
            barriers: true,
            ..want
        };
        assert!(f.check(&path, 1, &barriers).is_err());
    }

    #[test]
    fn shards_round_trip_through_their_files() {
        let dir = std::env::temp_dir().join(format!("twin-shard-{}", std::process::id()));
        let (_, f) = shards(10, 3, "a").swap_remove(2);
        let path = f.write(&dir).unwrap();
        assert_eq!(path.file_name().unwrap(), "shard-2-of-3.json");
        assert_eq!(ShardFile::read(&path).unwrap(), f);
        // Nothing but the shard is left in the folder.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn shard_specs_parse() {
        assert_eq!("3/8".parse::<ShardSpec>(), Ok(ShardSpec { k: 3, n: 8 }));
        assert!("8/8".parse::<ShardSpec>().is_err());
        assert!("x".parse::<ShardSpec>().is_err());
    }
}
