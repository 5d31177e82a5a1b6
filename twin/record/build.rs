//! Compiles the per-step protobuf schemas (`proto/`) once, with protox (a
//! protobuf compiler in Rust: no `protoc` needed), into everything the crate
//! uses of them:
//! - `<OUT_DIR>/<root>.fds`: the `FileDescriptorSet` of each channel schema's
//!   file and its imports, as written into the MCAP schema records;
//! - `<OUT_DIR>/all.fds`: all of them with their comments (source info),
//!   for the documentation test;
//! - `<OUT_DIR>/twin.rs`, `<OUT_DIR>/foxglove.rs`: the message types
//!   (prost), which encode and decode the messages.

use std::path::PathBuf;

use prost_build::Config;
use protox::prost::Message;

/// The files that declare channel schemas (relative to `proto/`), and the
/// name of each one's descriptor set.
const ROOTS: [(&str, &str); 2] = [
    ("twin/step.proto", "twin_step.fds"),
    ("foxglove/PosesInFrame.proto", "foxglove_poses.fds"),
];

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed=proto");
    let compiler = |source_info: bool| {
        let mut c = protox::Compiler::new(["proto"]).unwrap_or_else(|e| fail(&e));
        c.include_imports(true).include_source_info(source_info);
        c
    };
    for (root, name) in ROOTS {
        let mut c = compiler(false);
        c.open_file(root).unwrap_or_else(|e| fail(&e));
        write(&out.join(name), &c.encode_file_descriptor_set());
    }
    let mut c = compiler(true);
    c.open_files(ROOTS.map(|(root, _)| root))
        .unwrap_or_else(|e| fail(&e));
    let all = c.file_descriptor_set();
    write(&out.join("all.fds"), &all.encode_to_vec());
    Config::new()
        .out_dir(&out)
        // the documentation is the .proto (and docs/recording.md)
        .disable_comments(["."])
        .compile_fds(all)
        .unwrap_or_else(|e| fail(&e));
}

fn write(path: &std::path::Path, bytes: &[u8]) {
    std::fs::write(path, bytes).unwrap_or_else(|e| fail(&format!("{}: {e}", path.display())));
}

fn fail(e: &dyn std::fmt::Display) -> ! {
    panic!("twin-record: compiling proto/: {e}")
}
