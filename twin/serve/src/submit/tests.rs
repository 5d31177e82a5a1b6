use std::io::Write;
use std::path::PathBuf;

use super::*;
use crate::config::Overrides;

fn config() -> Config {
    let mut c = Config::load(None, &Overrides::default()).unwrap();
    c.limits.max_file_bytes = 1 << 20;
    c.limits.max_bundle_bytes = 2 << 20;
    c.limits.max_files = 4;
    c
}

fn python() -> PathBuf {
    std::env::var_os("TWIN_PYTHON").map_or_else(|| PathBuf::from("python3"), PathBuf::from)
}

fn staged(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("twin-serve-submit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn script(dir: &Path, source: &str, fields: &[(&str, &str)]) -> Received {
    std::fs::write(dir.join("exp.py"), source).unwrap();
    Received {
        text: fields
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        main: Some((Kind::Script, "exp.py".into())),
        ..Received::default()
    }
}

fn field_of(r: Result<Validated, ApiError>) -> (String, String, u16) {
    let e = r.expect_err("should be refused");
    (e.field.unwrap_or_default(), e.message, e.status.as_u16())
}

const OK: &str = "import rps.robotarium as robotarium\nr = robotarium.Robotarium(number_of_robots=2)\nr.debug()\n";

#[test]
fn a_script_with_its_declarations_is_accepted() {
    let d = staged("ok");
    let v = validate(
        &config(),
        &python(),
        &d,
        script(&d, OK, &[("robots", "2"), ("duration_s", "30")]),
    )
    .unwrap();
    assert_eq!(
        (v.settings.robots, v.settings.duration_s, v.settings.api),
        (2, 30.0, ApiGeneration::V2)
    );
    assert!(v.settings.barriers && v.world.is_none());
    assert_eq!(v.name, "exp");
    let v = validate(
        &config(),
        &python(),
        &d,
        script(
            &d,
            OK,
            &[
                ("robots", "2"),
                ("duration_s", "30"),
                ("barriers", "off"),
                ("api", "v1"),
            ],
        ),
    )
    .unwrap();
    let world = v.world.unwrap();
    assert!(world.contains("enabled = false"));
    // The world really has the barriers off, as the twin reads it.
    std::fs::write(d.join("world.toml"), &world).unwrap();
    let w = twin_script::world::World::load(&d.join("world.toml")).unwrap();
    assert!(!w.scene.safety.enabled);
}

#[test]
fn each_wrong_field_is_named() {
    let d = staged("fields");
    let c = config();
    for (fields, field, words) in [
        (
            &[("duration_s", "30")][..],
            "robots",
            "declares its number of robots",
        ),
        (
            &[("robots", "0"), ("duration_s", "30")][..],
            "robots",
            "1 to 50, not 0",
        ),
        (
            &[("robots", "51"), ("duration_s", "30")][..],
            "robots",
            "not 51",
        ),
        (
            &[("robots", "two"), ("duration_s", "30")][..],
            "robots",
            "whole number",
        ),
        (
            &[("robots", "2")][..],
            "duration_s",
            "declares its duration",
        ),
        (
            &[("robots", "2"), ("duration_s", "901")][..],
            "duration_s",
            "at most 900",
        ),
        (
            &[("robots", "2"), ("duration_s", "-1")][..],
            "duration_s",
            "more than 0",
        ),
        (
            &[("robots", "2"), ("duration_s", "3"), ("api", "v3")][..],
            "api",
            "\"v1\" or \"v2\"",
        ),
        (
            &[("robots", "2"), ("duration_s", "3"), ("barriers", "maybe")][..],
            "barriers",
            "on",
        ),
        (
            &[("robots", "2"), ("duration_s", "3"), ("colour", "red")][..],
            "colour",
            "unknown field",
        ),
    ] {
        let (f, m, status) = field_of(validate(&c, &python(), &d, script(&d, OK, fields)));
        assert_eq!((f.as_str(), status), (field, 400), "{fields:?}: {m}");
        assert!(m.contains(words), "{fields:?}: {m}");
    }
}

#[test]
fn a_syntax_error_is_refused_with_its_line() {
    let d = staged("syntax");
    let (f, m, _) = field_of(validate(
        &config(),
        &python(),
        &d,
        script(
            &d,
            "x = 1\ndef f(:\n    pass\n",
            &[("robots", "2"), ("duration_s", "3")],
        ),
    ));
    assert_eq!(f, "script");
    assert!(m.contains("exp.py line 2"), "{m}");
}

fn zip_with(path: &Path, entries: &[(&str, &[u8])]) {
    let mut z = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, data) in entries {
        if name.ends_with('/') {
            z.add_directory(*name, zip::write::SimpleFileOptions::default())
                .unwrap();
        } else {
            z.start_file(*name, zip::write::SimpleFileOptions::default())
                .unwrap();
            z.write_all(data).unwrap();
        }
    }
    z.finish().unwrap();
}

fn with_bundle(d: &Path, entries: &[(&str, &[u8])]) -> Result<Validated, ApiError> {
    let mut r = script(d, OK, &[("robots", "2"), ("duration_s", "3")]);
    zip_with(&d.join(BUNDLE_FILE), entries);
    r.bundle = true;
    validate(&config(), &python(), d, r)
}

#[test]
fn a_bundle_unpacks_next_to_the_script() {
    let d = staged("bundle");
    let v = with_bundle(&d, &[("logo.png", b"png"), ("table.csv", b"1,2")]).unwrap();
    assert_eq!(v.settings.files, ["logo.png", "table.csv"]);
    assert_eq!(std::fs::read(d.join("table.csv")).unwrap(), b"1,2");
    assert!(!d.join(BUNDLE_FILE).exists());
}

#[test]
fn a_bundle_cannot_escape_bomb_or_overwrite() {
    let d = staged("evil");
    let (f, m, s) = field_of(with_bundle(&d, &[("../evil.txt", b"x")]));
    assert_eq!((f.as_str(), s), ("bundle", 400), "{m}");
    assert!(!d.parent().unwrap().join("evil.txt").exists());
    let (_, m, s) = field_of(with_bundle(&d, &[("sub/", b""), ("sub/x.txt", b"x")]));
    assert_eq!(s, 400, "{m}");
    let (_, m, s) = field_of(with_bundle(&d, &[("exp.py", b"print('replaced')")]));
    assert_eq!(s, 400, "{m}");
    assert_eq!(std::fs::read_to_string(d.join("exp.py")).unwrap(), OK);
    // 64 MiB of zeros deflate to some 64 KiB: over the 1 MiB a file.
    let zeros = vec![0u8; 64 << 20];
    let (f, m, s) = field_of(with_bundle(&d, &[("zeros.bin", &zeros)]));
    assert_eq!((f.as_str(), s), ("bundle", 413), "{m}");
    assert!(!d.join("zeros.bin").exists());
    assert!(std::fs::metadata(d.join(BUNDLE_FILE)).unwrap().len() < 1 << 20);
    // Many small files: over the count.
    let many: Vec<(String, &[u8])> = (0..5).map(|i| (format!("f{i}.txt"), &b"x"[..])).collect();
    let many: Vec<(&str, &[u8])> = many.iter().map(|(n, b)| (n.as_str(), *b)).collect();
    let (_, _, s) = field_of(with_bundle(&d, &many));
    assert_eq!(s, 413);
}

#[test]
fn scenes_are_loaded_and_checked() {
    let d = staged("scene");
    let c = config();
    let scene = |text: &str, fields: &[(&str, &str)]| {
        std::fs::write(d.join("s.toml"), text).unwrap();
        let r = Received {
            text: fields
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            main: Some((Kind::Scene, "s.toml".into())),
            ..Received::default()
        };
        validate(&c, &python(), &d, r)
    };
    let good = "name = \"two\"\nduration_s = 2.0\n[[robots]]\nid = 0\npose = [0.0, 0.0, 0.0]\n[[robots]]\nid = 1\npose = [0.5, 0.0, 0.0]\n[controller.go_to_pose]\ngoals = [[0.0, 0.5, 0.0], [0.5, 0.5, 0.0]]\n";
    let v = scene(good, &[]).unwrap();
    assert_eq!(
        (
            v.settings.robots,
            v.settings.duration_s,
            v.settings.barriers
        ),
        (2, 2.0, true)
    );
    let (f, m, _) = field_of(scene(good, &[("robots", "3")]));
    assert_eq!(f, "robots", "{m}");
    assert!(m.contains("MismatchingNumbers"));
    let (f, _, _) = field_of(scene(good, &[("barriers", "off")]));
    assert_eq!(f, "barriers");
    let (f, m, _) = field_of(scene("duration_s = \"long\"\n", &[]));
    assert_eq!(f, "scene");
    assert!(m.contains("duration_s"), "{m}");
    let (f, m, _) = field_of(scene(&good.replace("2.0", "1000.0"), &[]));
    assert_eq!(f, "scene");
    assert!(m.contains("900"), "{m}");
}
