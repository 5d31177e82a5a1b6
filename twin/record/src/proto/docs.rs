//! `docs/recording.md`'s table of the per-step messages is made from
//! `twin/step.proto` (its messages, fields, numbers, types and comments):
//! the test fails when the two differ, and `TWIN_RECORD_BLESS=1` rewrites
//! the table.

use std::fmt::Write;

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{FileDescriptorProto, FileDescriptorSet};

/// Every `.proto` file with its comments (`build.rs`).
const ALL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/all.fds"));

const DOCS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/recording.md");
const BEGIN: &str = "<!-- begin step.proto table: made from twin/record/proto/twin/step.proto; TWIN_RECORD_BLESS=1 cargo test -p twin-record rewrites it -->\n";
const END: &str = "<!-- end step.proto table -->\n";
const BLESS_VAR: &str = "TWIN_RECORD_BLESS";

/// The comments of the element at `path` (source-info path), on one line.
fn comment(file: &FileDescriptorProto, path: &[i32]) -> String {
    let Some(info) = &file.source_code_info else {
        return String::new();
    };
    let Some(loc) = info.location.iter().find(|l| l.path == path) else {
        return String::new();
    };
    [loc.leading_comments(), loc.trailing_comments()]
        .iter()
        .flat_map(|c| c.lines())
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
        .replace('|', "\\|")
}

/// The table: a row per message and enum of `file`, then one per field or
/// value.
fn table(file: &FileDescriptorProto) -> String {
    // source-info path numbers of FileDescriptorProto, DescriptorProto
    // and EnumDescriptorProto
    const MESSAGE: i32 = 4;
    const ENUM: i32 = 5;
    const FIELD: i32 = 2;
    const VALUE: i32 = 2;
    let package = file.package();
    let mut t = String::from("| message / field | number | type | meaning |\n|---|---|---|---|\n");
    for (i, m) in (0..).zip(&file.message_type) {
        let what = comment(file, &[MESSAGE, i]);
        writeln!(t, "| **`{package}.{}`** | | message | {what} |", m.name()).unwrap();
        for (j, f) in (0..).zip(&m.field) {
            let ty = match f.r#type() {
                Type::Message | Type::Enum => {
                    format!("`{}`", f.type_name().trim_start_matches('.'))
                }
                scalar => format!(
                    "`{}`",
                    scalar
                        .as_str_name()
                        .trim_start_matches("TYPE_")
                        .to_lowercase()
                ),
            };
            let ty = if f.label() == Label::Repeated {
                format!("repeated {ty}")
            } else {
                ty
            };
            let what = comment(file, &[MESSAGE, i, FIELD, j]);
            writeln!(t, "| `{}` | {} | {ty} | {what} |", f.name(), f.number()).unwrap();
        }
    }
    for (i, e) in (0..).zip(&file.enum_type) {
        let what = comment(file, &[ENUM, i]);
        writeln!(t, "| **`{package}.{}`** | | enum | {what} |", e.name()).unwrap();
        for (j, v) in (0..).zip(&e.value) {
            let what = comment(file, &[ENUM, i, VALUE, j]);
            writeln!(t, "| `{}` | {} | | {what} |", v.name(), v.number()).unwrap();
        }
    }
    t
}

fn step_proto() -> FileDescriptorProto {
    let set = FileDescriptorSet::decode(ALL).expect("build.rs wrote a FileDescriptorSet");
    set.file
        .into_iter()
        .find(|f| f.name() == "twin/step.proto")
        .expect("build.rs compiled twin/step.proto")
}

#[test]
fn the_table_has_every_message_field_and_enum_value() {
    let file = step_proto();
    let t = table(&file);
    for m in &file.message_type {
        assert!(
            t.contains(&format!("**`twin.{}`**", m.name())),
            "{}",
            m.name()
        );
        for f in &m.field {
            let row = format!("| `{}` | {} |", f.name(), f.number());
            assert!(t.contains(&row), "{}.{}", m.name(), f.name());
        }
    }
    for e in &file.enum_type {
        for v in &e.value {
            assert!(t.contains(&format!("| `{}` | {} |", v.name(), v.number())));
        }
    }
    // and the comments came through
    assert!(t.contains(
        "| `velocities` | 3 | repeated `double` | [vx_mps, vy_mps, omega_radps] per robot (3 entries each). |"
    ));
    assert!(t.contains("| `FAULT` | 3 | | On a pad, but the charger reports a fault"));
    assert!(t.contains("| `a_kind` | 1 | `twin.BodyKind` |"));
}

#[test]
fn docs_recording_md_has_the_table_of_step_proto() {
    let docs = std::fs::read_to_string(DOCS).unwrap_or_else(|e| panic!("{DOCS}: {e}"));
    let (Some(a), Some(b)) = (docs.find(BEGIN), docs.find(END)) else {
        panic!("{DOCS}: no `{}` ... `{}` section", BEGIN.trim(), END.trim());
    };
    assert!(
        a < b,
        "{DOCS}: the table's end marker comes before its start"
    );
    let want = table(&step_proto());
    let have = &docs[a + BEGIN.len()..b];
    if have == want {
        return;
    }
    if std::env::var_os(BLESS_VAR).is_some() {
        let new = format!("{}{want}{}", &docs[..a + BEGIN.len()], &docs[b..]);
        std::fs::write(DOCS, new).unwrap_or_else(|e| panic!("{DOCS}: {e}"));
        eprintln!("rewrote the step.proto table in {DOCS}");
        return;
    }
    let first = have
        .lines()
        .zip(want.lines())
        .find(|(h, w)| h != w)
        .map_or_else(
            || {
                format!(
                    "{} lines there, {} in step.proto",
                    have.lines().count(),
                    want.lines().count()
                )
            },
            |(h, w)| format!("first difference:\n  docs:      {h}\n  step.proto: {w}"),
        );
    panic!(
        "docs/recording.md's table of the per-step messages differs from twin/record/proto/twin/step.proto ({first}); run with {BLESS_VAR}=1 to rewrite it"
    );
}
