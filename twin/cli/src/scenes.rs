//! `twin scenes`: list the bundled scenes.

use std::path::{Path, PathBuf};

use clap::Args;
use twin_core::scene::Scene;

use crate::Failure;

#[derive(Args)]
pub struct ScenesArgs {
    /// Folder to list (default: the repository's `scenes/`).
    #[arg(long)]
    dir: Option<PathBuf>,
}

/// The bundled scenes folder: `scenes/` next to the workspace root, or in
/// the current directory.
pub fn default_dir() -> PathBuf {
    let here = Path::new("scenes");
    if here.is_dir() {
        return here.to_path_buf();
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

pub fn scenes(args: &ScenesArgs) -> Result<(), Failure> {
    let dir = args.dir.clone().unwrap_or_else(default_dir);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Failure::input(format!("cannot list {}: {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    for p in paths {
        match Scene::load(&p) {
            Ok(s) => {
                let first = s.description.lines().next().unwrap_or("").trim();
                let n = s.robots.len();
                let robots = if n == 1 { "robot " } else { "robots" };
                println!(
                    "{:<20} {n:>3} {robots}  {:>5.0} s  {}",
                    s.name, s.duration_s, first
                );
            }
            Err(e) => println!("{:<20} (invalid: {})", p.display(), e.message),
        }
    }
    Ok(())
}
