//! Verifications made in shards (`twin verify ... --shard K/N`) and their
//! merge (`twin verify merge DIR...`): the union of the shards' runs is
//! exactly a one-machine verification's, so the merge writes the same
//! `verification.json` and certificate, byte for byte.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use twin_core::verify::{Basis, RunRow, aggregate_rows};

use crate::Failure;

/// Format tag of a shard file.
pub const FORMAT: &str = "twin.verify-shard/1";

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

impl ShardFile {
    /// The file name of shard `spec`.
    #[must_use]
    pub fn name(spec: ShardSpec) -> String {
        format!("shard-{}-of-{}.json", spec.k, spec.n)
    }

    /// Writes the shard into `dir`; returns its path.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, Failure> {
        let path = dir.join(Self::name(ShardSpec {
            k: self.shard[0],
            n: self.shard[1],
        }));
        let json = serde_json::to_string_pretty(self).expect("shards serialize");
        crate::verify::write(&path, &json)?;
        Ok(path)
    }
}

/// The shard files in `paths` (folders are searched for `shard-*-of-*.json`).
fn shard_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let entries = std::fs::read_dir(p)
                .map_err(|e| Failure::input(format!("cannot read {}: {e}", p.display())))?;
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
            return Err(Failure::input(format!(
                "{}: no such file or folder",
                p.display()
            )));
        }
    }
    if out.is_empty() {
        return Err(Failure::input(
            "no shard files (shard-K-of-N.json) in the folders given",
        ));
    }
    Ok(out)
}

/// Reads and checks the shards in `paths` and aggregates their runs: the
/// verification one machine would have made.
pub fn merge(paths: &[PathBuf]) -> Result<twin_core::verify::Verification, Failure> {
    let files = shard_files(paths)?;
    let mut shards: Vec<(PathBuf, ShardFile)> = Vec::with_capacity(files.len());
    for f in files {
        let text = std::fs::read_to_string(&f)
            .map_err(|e| Failure::input(format!("cannot read {}: {e}", f.display())))?;
        let shard: ShardFile = serde_json::from_str(&text)
            .map_err(|e| Failure::input(format!("{} is not a shard file: {e}", f.display())))?;
        if shard.format != FORMAT {
            return Err(Failure::input(format!(
                "{}: format {} is not {FORMAT}",
                f.display(),
                shard.format
            )));
        }
        shards.push((f, shard));
    }
    let (first_path, first) = &shards[0];
    let n = first.shard[1];
    let mismatch =
        |path: &Path, what: &str, a: &dyn std::fmt::Display, b: &dyn std::fmt::Display| {
            Failure::input(format!(
                "{} does not belong with {}: its {what} is {a}, not {b}",
                path.display(),
                first_path.display()
            ))
        };
    for (path, s) in &shards[1..] {
        if s.basis.content_hash != first.basis.content_hash {
            return Err(mismatch(
                path,
                "content (scene or script hash)",
                &s.basis.content_hash,
                &first.basis.content_hash,
            ));
        }
        if s.basis.seed != first.basis.seed {
            return Err(mismatch(path, "seed", &s.basis.seed, &first.basis.seed));
        }
        if s.runs != first.runs {
            return Err(mismatch(path, "run count", &s.runs, &first.runs));
        }
        if s.shard[1] != n {
            return Err(mismatch(path, "number of shards", &s.shard[1], &n));
        }
        if s.twin_version != first.twin_version {
            return Err(mismatch(
                path,
                "twin version",
                &s.twin_version,
                &first.twin_version,
            ));
        }
        if s.barriers != first.barriers {
            return Err(mismatch(
                path,
                "barriers setting",
                &s.barriers,
                &first.barriers,
            ));
        }
        if s.basis != first.basis {
            return Err(mismatch(
                path,
                "experiment (robots, thresholds or name)",
                &s.basis.name,
                &first.basis.name,
            ));
        }
    }
    let mut by_k: Vec<Option<&ShardFile>> = vec![None; n];
    for (path, s) in &shards {
        let k = s.shard[0];
        if k >= n {
            return Err(Failure::input(format!(
                "{}: shard {k} of {n} does not exist",
                path.display()
            )));
        }
        if by_k[k].is_some() {
            return Err(Failure::input(format!(
                "shard {k} of {n} is given twice ({})",
                path.display()
            )));
        }
        let want = twin_core::verify::shard_runs(s.runs, k, n);
        let have: Vec<usize> = s.rows.iter().map(|r| r.run).collect();
        if have != want.clone().collect::<Vec<_>>() {
            return Err(Failure::input(format!(
                "{}: shard {k} of {n} should hold runs {}..{} but holds {} runs",
                path.display(),
                want.start,
                want.end,
                have.len()
            )));
        }
        by_k[k] = Some(s);
    }
    let missing: Vec<String> = by_k
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(k, _)| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(Failure::input(format!(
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
