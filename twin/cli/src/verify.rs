//! `twin verify <scene>`: Monte Carlo verification, and the certificate that
//! lets a scene run without online barriers.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;
use twin_core::verify::{Stats, Verification, VerifyOptions, verify as run_verification};

use crate::Failure;

/// Runs a verification must have to let a scene bypass the barriers (the
/// testbed's policy).
pub const MIN_RUNS_FOR_BYPASS: usize = 50;

#[derive(Args)]
pub struct VerifyArgs {
    /// The scene file (`.toml`) or experiment script (`.py`); or `merge`
    /// followed by the folders (or files) of a verification's shards.
    pub scene: PathBuf,
    /// With `merge`: the shards' folders or files.
    #[arg(hide = true)]
    pub more: Vec<PathBuf>,
    /// Make only shard K of N of the runs (K from 0), with the same seeds as
    /// the whole verification, into `<out>/shard-K-of-N.json`; `twin verify
    /// merge` puts the shards together.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<crate::shard::ShardSpec>,
    /// Number of Monte Carlo runs.
    #[arg(long, default_value_t = 50)]
    pub runs: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Verify with the barrier certificates on (default: off, since the
    /// point is to decide whether they may be bypassed).
    #[arg(long)]
    pub barriers: bool,
    /// Output folder (default: recordings/<scene name>); the result is
    /// written there as verification.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub script: crate::script::ScriptOptions,
}

/// Where certificates are kept, by scene hash: `$TWIN_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/twin`, else `~/.cache/twin`.
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("TWIN_CACHE_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME") {
        return PathBuf::from(d).join("twin");
    }
    std::env::var_os("HOME").map_or_else(
        || PathBuf::from(".twin-cache"),
        |h| PathBuf::from(h).join(".cache/twin"),
    )
}

/// The certificate path of a scene content hash.
pub fn certificate_path(scene_hash: &str) -> PathBuf {
    cache_dir()
        .join("verifications")
        .join(format!("{scene_hash}.json"))
}

pub fn verify(args: &VerifyArgs) -> Result<(), Failure> {
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    if args.scene.as_os_str() == "merge" {
        let v = crate::shard::merge(&args.more)?;
        let name = v.scene.clone();
        return finish(&v, &args.more[0], &name, args);
    }
    if !args.more.is_empty() {
        return Err(Failure::input(format!(
            "unexpected argument {} (one scene or script at a time)",
            args.more[0].display()
        )));
    }
    if crate::script::is_script(&args.scene) {
        return crate::script::verify(args, jobs);
    }
    let scene = Scene::load(&args.scene).map_err(Failure::input)?;
    let options = VerifyOptions {
        runs: args.runs.max(1),
        jobs,
        barriers: args.barriers,
    };
    if let Some(spec) = args.shard {
        let range = twin_core::verify::shard_runs(options.runs, spec.k, spec.n);
        let bar = progress(range.len() as u64);
        let rows = twin_core::verify::verify_runs(
            &scene,
            &ControllerRegistry::builtin(),
            &options,
            range,
            &|done| bar.set_position(done as u64),
        )
        .map_err(Failure::input)?;
        bar.finish_and_clear();
        let mut verified = scene.clone();
        verified.safety.enabled = options.barriers;
        let basis = twin_core::verify::Basis::of(&verified);
        return write_shard(basis, rows, &options, spec, &scene.name, args);
    }
    let bar = progress(options.runs as u64);
    let result = run_verification(&scene, &ControllerRegistry::builtin(), &options, &|done| {
        bar.set_position(done as u64)
    })
    .map_err(Failure::input)?;
    bar.finish_and_clear();
    finish(&result, &args.scene, &scene.name, args)
}

/// Writes shard `spec` of a verification into `<out>/shard-K-of-N.json`.
pub fn write_shard(
    basis: twin_core::verify::Basis,
    rows: Vec<twin_core::verify::RunRow>,
    options: &VerifyOptions,
    spec: crate::shard::ShardSpec,
    name: &str,
    args: &VerifyArgs,
) -> Result<(), Failure> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("recordings").join(name));
    let file = crate::shard::ShardFile {
        format: crate::shard::FORMAT.to_string(),
        twin_version: env!("CARGO_PKG_VERSION").to_string(),
        runs: options.runs,
        shard: [spec.k, spec.n],
        barriers: options.barriers,
        basis,
        rows,
    };
    let path = file.write(&out)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&file).expect("shards serialize")
        );
    } else {
        println!(
            "twin verify: shard {} of {} ({} runs of {}) written to {}\n  merge: twin verify merge {}",
            spec.k,
            spec.n,
            file.rows.len(),
            file.runs,
            path.display(),
            out.display()
        );
    }
    Ok(())
}

/// A progress bar over `runs` runs, on a terminal only.
pub fn progress(runs: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(runs);
    b.set_style(
        ProgressStyle::with_template("{spinner} verifying {bar:40} {pos}/{len} runs  eta {eta}")
            .expect("template"),
    );
    b
}

/// Writes a verification (`<out>/verification.json`, and the certificate
/// of a barrier-free one) and reports it.
pub fn finish(
    result: &Verification,
    path: &Path,
    name: &str,
    args: &VerifyArgs,
) -> Result<(), Failure> {
    let json = serde_json::to_string_pretty(result).expect("verifications serialize");
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("recordings").join(name));
    write(&out.join("verification.json"), &json)?;
    if !result.barriers {
        write(&certificate_path(&result.scene_hash), &json)?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{}", text(result, path));
    }
    Ok(())
}

pub fn write(path: &Path, text: &str) -> Result<(), Failure> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::run(format!("cannot create {}: {e}", dir.display())))?;
    }
    std::fs::write(path, text)
        .map_err(|e| Failure::run(format!("cannot write {}: {e}", path.display())))
}

fn row(name: &str, s: &Stats, digits: usize) -> String {
    format!(
        "  {name:<16} {:>12.d$} {:>12.d$} {:>12.d$} {:>12.d$}   [{:.d$}, {:.d$}]\n",
        s.mean,
        s.std,
        s.min,
        s.max,
        s.ci95[0],
        s.ci95[1],
        d = digits
    )
}

pub fn text(v: &Verification, path: &Path) -> String {
    let mut o = format!(
        "twin verify: {} ({}), {} runs, barriers {}\n\n  {:<16} {:>12} {:>12} {:>12} {:>12}   95 % interval of the mean\n",
        v.scene,
        path.display(),
        v.runs,
        if v.barriers { "on" } else { "off" },
        "",
        "mean",
        "std",
        "min",
        "max"
    );
    o += &row("damage D (J)", &v.damage_j, 6);
    o += &row("S", &v.safety_score, 3);
    for r in &v.robots {
        o += &row(&format!("robot {} D_i (J)", r.id), &r.damage_j, 6);
        o += &row(&format!("robot {} s_i", r.id), &r.safety_score, 3);
    }
    o += &format!(
        "\n  runs with damage: {} of {}; closest approach {}\n",
        v.runs_with_damage,
        v.runs,
        v.min_pair_distance_m
            .map_or("-".to_string(), |d| format!("{d:.4} m"))
    );
    let c = &v.checks;
    o += &format!(
        "  end-of-run checks over all runs: {} steps outside boundaries, {} too close, {} over actuator limits ({} steps)\n",
        c.outside_boundaries_steps, c.too_close_steps, c.actuator_limit_steps, c.steps
    );
    o += &format!(
        "\n  verdict: {}\n",
        if v.may_run_without_barriers {
            "MAY run without online barriers"
        } else {
            "may NOT run without online barriers"
        }
    );
    for r in &v.reasons {
        o += &format!("    {r}\n");
    }
    if v.may_run_without_barriers && v.runs < MIN_RUNS_FOR_BYPASS {
        o += &format!(
            "    (but `twin run` accepts a bypass only after at least {MIN_RUNS_FOR_BYPASS} runs)\n"
        );
    }
    o
}

/// Whether `scene` may run with its barriers off: a certificate for its exact
/// content (`explicit`, or the cache's) that passed with enough runs.
pub fn bypass_allowed(scene: &Scene, explicit: Option<&Path>) -> Result<(), Failure> {
    bypass_allowed_for(&scene.content_hash(), &scene.file, explicit)
}

/// Whether the experiment at `file` whose content hashes to `hash` may run
/// with its barriers off (see [`bypass_allowed`]).
pub fn bypass_allowed_for(hash: &str, file: &Path, explicit: Option<&Path>) -> Result<(), Failure> {
    let path = explicit.map_or_else(|| certificate_path(hash), Path::to_path_buf);
    let how = format!("run `twin verify {}` first (it must pass)", file.display());
    let text = std::fs::read_to_string(&path).map_err(|_| {
        Failure::input(format!(
            "{} asks to run without online barriers (safety.enabled = false) but has no verification for its current content; {how}",
            file.display()
        ))
    })?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Failure::input(format!("{} is not a verification: {e}", path.display())))?;
    if v["scene_hash"].as_str() != Some(hash) {
        return Err(Failure::input(format!(
            "the verification {} is for other content of the scene (it was edited since); {how}",
            path.display()
        )));
    }
    if v["barriers"].as_bool() != Some(false) {
        return Err(Failure::input(format!(
            "the verification {} ran with barriers on; {how}",
            path.display()
        )));
    }
    if v["runs"].as_u64().unwrap_or(0) < MIN_RUNS_FOR_BYPASS as u64 {
        return Err(Failure::input(format!(
            "the verification {} has fewer than {MIN_RUNS_FOR_BYPASS} runs; {how}",
            path.display()
        )));
    }
    if v["may_run_without_barriers"].as_bool() != Some(true) {
        return Err(Failure::input(format!(
            "{} failed verification, so it may not run without online barriers: {}",
            file.display(),
            v["reasons"]
                .as_array()
                .map(|r| r
                    .iter()
                    .filter_map(|x| x.as_str())
                    .collect::<Vec<_>>()
                    .join("; "))
                .unwrap_or_default()
        )));
    }
    Ok(())
}
