//! Validation of a submission, at once and with errors naming the field: the
//! main file (a script that compiles, or a scene the twin loads), robots
//! 1-50, duration at most 900 s, the API generation, barriers on or off,
//! extra files within the limits (a zip bundle unpacked with the same
//! limits, whatever its headers claim).

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use twin_core::checks::ApiGeneration;
use twin_core::control::ControllerRegistry;
use twin_core::scene::{RobotKind, Scene};

use crate::blobs::safe_name;
use crate::config::{Config, Limits};
use crate::experiments::{Kind, Settings};
use crate::http::error::ApiError;

/// The staged file name of a bundle (user names cannot start with '.').
pub const BUNDLE_FILE: &str = ".bundle.zip";

/// What the form held, its files already in the staging folder.
#[derive(Debug, Default)]
pub struct Received {
    /// Text fields by name (each at most once).
    pub text: BTreeMap<String, String>,
    /// The main file: a script or a scene, and its name.
    pub main: Option<(Kind, String)>,
    /// Extra files' names.
    pub files: Vec<String>,
    /// Whether a bundle was uploaded (as [`BUNDLE_FILE`]).
    pub bundle: bool,
}

/// A validated submission.
#[derive(Debug)]
pub struct Validated {
    pub name: String,
    pub settings: Settings,
    /// The world file a script runs in, when it asked for barriers off.
    pub world: Option<String>,
}

fn text<'a>(r: &'a Received, field: &str) -> Option<&'a str> {
    r.text
        .get(field)
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
}

fn number<T: std::str::FromStr>(
    r: &Received,
    field: &str,
    what: &str,
) -> Result<Option<T>, ApiError> {
    text(r, field)
        .map(|v| {
            v.parse::<T>()
                .map_err(|_| ApiError::field(field, format!("{field} must be {what}, not {v:?}")))
        })
        .transpose()
}

fn barriers(r: &Received) -> Result<Option<bool>, ApiError> {
    Ok(match text(r, "barriers") {
        None => None,
        Some("on" | "true" | "1" | "yes") => Some(true),
        Some("off" | "false" | "0" | "no") => Some(false),
        Some(v) => {
            return Err(ApiError::field(
                "barriers",
                format!("barriers must be \"on\" or \"off\", not {v:?}"),
            ));
        }
    })
}

/// Checks everything `r` holds (files in `staged`), unpacking a bundle.
/// Blocking: it may start Python to compile the script.
pub fn validate(
    config: &Config,
    python: &Path,
    staged: &Path,
    mut r: Received,
) -> Result<Validated, ApiError> {
    const KNOWN: [&str; 6] = ["robots", "duration_s", "api", "barriers", "seed", "name"];
    if let Some(k) = r.text.keys().find(|k| !KNOWN.contains(&k.as_str())) {
        return Err(ApiError::field(
            k,
            format!(
                "unknown field {k:?} (known: script or scene, files, bundle, {})",
                KNOWN.join(", ")
            ),
        ));
    }
    let Some((kind, main)) = r.main.clone() else {
        return Err(ApiError::field(
            "script",
            "no experiment: send the main file as the field `script` (.py) or `scene` (.toml)",
        ));
    };
    if r.bundle {
        unpack(
            &staged.join(BUNDLE_FILE),
            staged,
            &main,
            &mut r.files,
            &config.limits,
        )?;
        let _ = std::fs::remove_file(staged.join(BUNDLE_FILE));
    }
    let name = match text(&r, "name") {
        Some(n) if n.chars().count() > 100 || n.chars().any(char::is_control) => {
            return Err(ApiError::field(
                "name",
                "name must be at most 100 printable characters",
            ));
        }
        Some(n) => n.to_string(),
        None => main
            .rsplit_once('.')
            .map_or(main.as_str(), |(s, _)| s)
            .to_string(),
    };
    let seed = number::<u64>(&r, "seed", "a whole number from 0 to 2^64 - 1")?;
    let limits = &config.testbed;
    let robots = number::<usize>(&r, "robots", "a whole number")?;
    if let Some(n) = robots
        && !(1..=limits.max_robots).contains(&n)
    {
        return Err(ApiError::field(
            "robots",
            format!("robots must be 1 to {}, not {n}", limits.max_robots),
        ));
    }
    let duration_s = number::<f64>(&r, "duration_s", "a number of seconds")?;
    if let Some(d) = duration_s
        && !(d > 0.0 && d <= limits.max_duration_s)
    {
        return Err(ApiError::field(
            "duration_s",
            format!(
                "duration_s must be more than 0 and at most {} s (the testbed's limit), not {d}",
                limits.max_duration_s
            ),
        ));
    }
    let api = text(&r, "api")
        .map(|v| {
            v.parse::<ApiGeneration>().map_err(|_| {
                ApiError::field("api", format!("api must be \"v1\" or \"v2\", not {v:?}"))
            })
        })
        .transpose()?;
    let mut files = r.files.clone();
    files.sort();
    let main_path = staged.join(&main);
    match kind {
        Kind::Script => {
            let robots = robots.ok_or_else(|| {
                ApiError::field(
                    "robots",
                    "a script declares its number of robots: send `robots` (1 to 50)",
                )
            })?;
            let duration_s = duration_s.ok_or_else(|| {
                ApiError::field(
                    "duration_s",
                    "a script declares its duration: send `duration_s` (at most 900)",
                )
            })?;
            let source =
                std::fs::read(&main_path).map_err(|e| ApiError::internal(e.to_string()))?;
            compile(python, &main_path, &main)?;
            let api = api
                .unwrap_or_else(|| twin_script::api::detect(&String::from_utf8_lossy(&source)).api);
            let barriers = barriers(&r)?.unwrap_or(true);
            let world = (!barriers).then(|| barrier_free_world(api));
            Ok(Validated {
                name,
                settings: Settings {
                    kind,
                    main,
                    files,
                    robots,
                    duration_s,
                    api,
                    barriers,
                    seed,
                    mixed: false,
                },
                world,
            })
        }
        Kind::Scene => {
            if !files.is_empty() {
                return Err(ApiError::field(
                    "files",
                    "a scene takes no extra files (they are for scripts)",
                ));
            }
            if api.is_some() {
                return Err(ApiError::field(
                    "api",
                    "api is for scripts; a scene's robot model sets it",
                ));
            }
            let scene = Scene::load(&main_path)
                .and_then(|s| ControllerRegistry::builtin().build(&s).map(|_| s))
                .map_err(|e| {
                    ApiError::field(
                        "scene",
                        e.to_string().replace(&staged.display().to_string(), ""),
                    )
                })?;
            let n = scene.robots.len();
            if !(1..=limits.max_robots).contains(&n) {
                return Err(ApiError::field(
                    "scene",
                    format!(
                        "the scene has {n} robots; an experiment has 1 to {}",
                        limits.max_robots
                    ),
                ));
            }
            if let Some(declared) = robots
                && declared != n
            {
                return Err(ApiError::field(
                    "robots",
                    format!(
                        "robots says {declared} but the scene has {n} (the testbed's MismatchingNumbers)"
                    ),
                ));
            }
            if scene.duration_s > limits.max_duration_s {
                return Err(ApiError::field(
                    "scene",
                    format!(
                        "the scene's duration_s is {} s; the testbed's limit is {} s",
                        scene.duration_s, limits.max_duration_s
                    ),
                ));
            }
            if let Some(d) = duration_s
                && (d - scene.duration_s).abs() > 1e-9
            {
                return Err(ApiError::field(
                    "duration_s",
                    format!(
                        "duration_s says {d} but the scene's is {}",
                        scene.duration_s
                    ),
                ));
            }
            if let Some(b) = barriers(&r)?
                && b != scene.safety.enabled
            {
                return Err(ApiError::field(
                    "barriers",
                    format!(
                        "barriers says {} but the scene's [safety] enabled = {}: a scene says it itself",
                        if b { "on" } else { "off" },
                        scene.safety.enabled
                    ),
                ));
            }
            let mixed = scene.robots.iter().any(|r| r.kind == RobotKind::Physical);
            if mixed && config.bridge.is_none() {
                return Err(ApiError::field(
                    "scene",
                    "the scene has robots of kind \"physical\" but this service has no robots (no `bridge` in its config)",
                ));
            }
            Ok(Validated {
                name,
                settings: Settings {
                    kind,
                    main,
                    files,
                    robots: n,
                    duration_s: scene.duration_s,
                    api: scene.api_generation(),
                    barriers: scene.safety.enabled,
                    seed,
                    mixed,
                },
                world: None,
            })
        }
    }
}

/// The testbed's world for `api` with the twin's online barriers off.
#[must_use]
pub fn barrier_free_world(api: ApiGeneration) -> String {
    let base = twin_script::world::World::testbed(api).source;
    format!(
        "{base}# Submitted with barriers off: it runs only with a passing verification.\nenabled = false\n"
    )
}

/// Compiles the script with `python` (no code runs): a syntax error is the
/// user's, with its line.
fn compile(python: &Path, path: &Path, name: &str) -> Result<(), ApiError> {
    const CHECK: &str = "import sys\n\
src = open(sys.argv[1], 'rb').read()\n\
try:\n    compile(src, sys.argv[2], 'exec', dont_inherit=True)\n\
except SyntaxError as e:\n    print(f'{sys.argv[2]} line {e.lineno}: {e.msg}' + (f': {e.text.strip()}' if e.text else '')); sys.exit(3)\n\
except ValueError as e:\n    print(f'{sys.argv[2]}: {e}'); sys.exit(3)\n";
    let mut child = Command::new(python)
        .args(["-I", "-c", CHECK])
        .arg(path)
        .arg(name)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| {
            ApiError::internal(format!(
                "cannot start {} to check the script: {e}",
                python.display()
            ))
        })?;
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child
            .try_wait()
            .map_err(|e| ApiError::internal(e.to_string()))?
        {
            break s;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            return Err(ApiError::field(
                "script",
                "the script took too long to compile",
            ));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut out = String::new();
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut out);
    }
    match status.code() {
        Some(0) => Ok(()),
        Some(3) => Err(ApiError::field(
            "script",
            format!("the script does not parse: {}", out.trim()),
        )),
        _ => {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            Err(ApiError::internal(format!(
                "checking the script failed ({status}): {}",
                err.trim()
            )))
        }
    }
}

/// Unpacks the zip at `zip_path` into `dir`: plain file names only, none
/// twice, none the main file's, within the file count, each file's and the
/// total's size, counting the bytes really inflated (a header may lie).
fn unpack(
    zip_path: &Path,
    dir: &Path,
    main: &str,
    files: &mut Vec<String>,
    limits: &Limits,
) -> Result<(), ApiError> {
    let bad = |m: String| ApiError::field("bundle", m);
    let f = std::fs::File::open(zip_path).map_err(|e| ApiError::internal(e.to_string()))?;
    let mut z = zip::ZipArchive::new(f)
        .map_err(|e| bad(format!("the bundle is not a readable zip: {e}")))?;
    let mut names: BTreeSet<String> = files.iter().cloned().collect();
    let mut total = 0u64;
    for i in 0..z.len() {
        let mut entry = z
            .by_index(i)
            .map_err(|e| bad(format!("bundle entry {i}: {e}")))?;
        let name = entry
            .name()
            .map_err(|e| bad(format!("bundle entry {i}: its name is not readable: {e}")))?
            .to_string();
        if entry.is_dir() {
            return Err(bad(format!(
                "the bundle has a folder ({name}); put its files at the top: they go next to the script"
            )));
        }
        safe_name(&name).map_err(|m| bad(format!("bundle entry: {m}")))?;
        if name == main || !names.insert(name.clone()) {
            return Err(bad(format!("the file {name:?} is given twice")));
        }
        if names.len() > limits.max_files {
            return Err(ApiError::too_large(
                "bundle",
                format!("more than {} extra files", limits.max_files),
            ));
        }
        let over = |what: &str| {
            ApiError::too_large(
                "bundle",
                format!(
                    "{what} (the limits: {} bytes a file, {} bytes in all)",
                    limits.max_file_bytes, limits.max_bundle_bytes
                ),
            )
        };
        if entry.size() > limits.max_file_bytes || total + entry.size() > limits.max_bundle_bytes {
            return Err(over(&format!("{name:?} unpacks to {} bytes", entry.size())));
        }
        let cap = limits.max_file_bytes.min(limits.max_bundle_bytes - total);
        let out_path = dir.join(&name);
        let mut out =
            std::fs::File::create(&out_path).map_err(|e| ApiError::internal(e.to_string()))?;
        let n = std::io::copy(&mut (&mut entry).take(cap + 1), &mut out)
            .map_err(|e| bad(format!("bundle entry {name:?}: {e}")))?;
        if n > cap {
            drop(out);
            let _ = std::fs::remove_file(&out_path);
            return Err(over(&format!("{name:?} unpacks to more than it says")));
        }
        total += n;
        files.push(name);
    }
    Ok(())
}

#[cfg(test)]
mod tests;
