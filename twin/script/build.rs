//! Embeds the `rps` package (`twin/python/rps`) in the crate, so the twin
//! binary carries the package its scripts import.

use std::fmt::Write;
use std::path::{Path, PathBuf};

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"))
        .join("../python");
    let mut files = Vec::new();
    collect(&root, &root.join("rps"), &mut files);
    files.sort();
    let mut code = String::from("&[\n");
    for (rel, abs) in &files {
        let _ = writeln!(code, "    ({rel:?}, include_bytes!({abs:?}) as &[u8]),");
        println!("cargo:rerun-if-changed={abs}");
    }
    code.push_str("]\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets it")).join("package.rs");
    std::fs::write(out, code).expect("write the package list");
}

fn collect(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
    println!("cargo:rerun-if-changed={}", dir.display());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        if path.is_dir() {
            if e.file_name() != "__pycache__" {
                collect(root, &path, out);
            }
        } else if path.extension().is_some_and(|x| x == "py" || x == "typed") {
            let rel = path
                .strip_prefix(root)
                .expect("under root")
                .to_string_lossy()
                .replace('\\', "/");
            let abs = path.canonicalize().expect("exists");
            out.push((rel, abs.to_string_lossy().into_owned()));
        }
    }
}
