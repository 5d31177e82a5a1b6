//! `twin sweep <scene> --set KEY=V1,V2,...`: runs or verifies every point
//! of a parameter grid and writes one table (`sweep.csv`), the points'
//! results (`sweep.json`) and a plot of the verdict metrics over the grid
//! (`sweep.png`). Shardable over the grid's points like `twin verify`.

use std::path::{Path, PathBuf};

use clap::Args;
use serde::{Deserialize, Serialize};
use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_core::verify::{VerifyOptions, shard_runs, verify};

use crate::Failure;
use crate::shard::ShardSpec;

#[derive(Args)]
pub struct SweepArgs {
    /// The scene file; or `merge` followed by the folders of a sweep's shards.
    pub scene: PathBuf,
    /// With `merge`: the shards' folders or files.
    #[arg(hide = true)]
    pub more: Vec<PathBuf>,
    /// A parameter and its values, `section.key=V1,V2,...` (TOML values; an
    /// array value in brackets, e.g. `noise.observation_std=[0.001,0.001,0.01],[0.004,0.004,0.02]`).
    /// Repeat for more parameters: the grid is every combination.
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    pub sets: Vec<String>,
    /// Monte Carlo runs per point.
    #[arg(long, default_value_t = 50)]
    pub runs: usize,
    /// One run per point (with the scene's barriers) instead of a verification.
    #[arg(long)]
    pub run: bool,
    /// Verify with the barrier certificates on.
    #[arg(long)]
    pub barriers: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Only shard K of N of the grid's points, into `<out>/sweep-shard-K-of-N.json`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<ShardSpec>,
    /// Output folder (default: recordings/<scene name>-sweep).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One grid parameter and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub key: String,
    /// The values as given (TOML).
    pub values: Vec<String>,
}

/// The results of one point of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRow {
    pub point: usize,
    /// The parameter values of the point, in axis order.
    pub values: Vec<String>,
    pub runs: usize,
    pub mean_safety_score: f64,
    pub std_safety_score: f64,
    pub mean_damage_j: f64,
    /// The lowest robot's expected `s_i`.
    pub min_robot_safety_score: f64,
    pub runs_with_damage: usize,
    pub outside_boundaries_steps: u64,
    pub too_close_pairs: u64,
    pub actuator_limit_steps: u64,
    pub min_pair_distance_m: Option<f64>,
    pub may_run_without_barriers: bool,
}

/// A shard of a sweep, as written to `sweep-shard-K-of-N.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepShard {
    pub format: String,
    pub twin_version: String,
    pub scene: String,
    pub scene_hash: String,
    pub axes: Vec<Axis>,
    pub points: usize,
    pub runs: usize,
    pub run_only: bool,
    pub barriers: bool,
    pub shard: [usize; 2],
    pub rows: Vec<PointRow>,
}

const FORMAT: &str = "twin.sweep-shard/1";

/// Splits `V1,V2,...` at the commas outside brackets.
fn split_values(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let (mut depth, mut cur) = (0i32, String::new());
    for c in s.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            ',' if depth == 0 => {
                out.push(std::mem::take(&mut cur).trim().to_string());
                continue;
            }
            _ => {}
        }
        cur.push(c);
    }
    if !cur.trim().is_empty() {
        out.push(cur.trim().to_string());
    }
    out
}

/// The axes of `--set` arguments.
pub fn axes(sets: &[String]) -> Result<Vec<Axis>, Failure> {
    let mut out: Vec<Axis> = Vec::new();
    for s in sets {
        let (key, values) = s.split_once('=').ok_or_else(|| {
            Failure::input(format!(
                "--set {s}: expected KEY=V1,V2,... (e.g. safety.gain=10,50,100)"
            ))
        })?;
        let key = key.trim().to_string();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(Failure::input(format!(
                "--set {s}: `{key}` is not a dotted key"
            )));
        }
        if out.iter().any(|a| a.key == key) {
            return Err(Failure::input(format!("--set {key} is given twice")));
        }
        let values = split_values(values);
        if values.is_empty() {
            return Err(Failure::input(format!("--set {key}: no values")));
        }
        for v in &values {
            parse_value(v).map_err(|e| {
                Failure::input(format!("--set {key}: `{v}` is not a TOML value: {e}"))
            })?;
        }
        out.push(Axis { key, values });
    }
    if out.is_empty() {
        return Err(Failure::input("give at least one --set KEY=V1,V2,..."));
    }
    Ok(out)
}

fn parse_value(v: &str) -> Result<toml::Value, String> {
    let t: toml::Table = format!("v = {v}")
        .parse()
        .map_err(|e: toml::de::Error| e.message().to_string())?;
    Ok(t["v"].clone())
}

/// Every point of the grid: the value index of each axis, the last axis
/// fastest.
fn grid(axes: &[Axis]) -> Vec<Vec<usize>> {
    let mut points = vec![Vec::new()];
    for a in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..a.values.len()).map(move |i| {
                    let mut q = p.clone();
                    q.push(i);
                    q
                })
            })
            .collect();
    }
    points
}

/// `source` with the point's values set (tables created as needed).
fn with_values(source: &str, axes: &[Axis], point: &[usize]) -> Result<String, Failure> {
    let mut doc: toml::Table = source.parse().map_err(|e: toml::de::Error| {
        Failure::input(format!("the scene does not parse: {}", e.message()))
    })?;
    for (a, &i) in axes.iter().zip(point) {
        let parts: Vec<&str> = a.key.split('.').collect();
        let mut table = &mut doc;
        for part in &parts[..parts.len() - 1] {
            let entry = table
                .entry((*part).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = entry.as_table_mut().ok_or_else(|| {
                Failure::input(format!(
                    "--set {}: `{part}` is not a table in the scene",
                    a.key
                ))
            })?;
        }
        let value = parse_value(&a.values[i]).map_err(Failure::input)?;
        table.insert(parts[parts.len() - 1].to_string(), value);
    }
    toml::to_string(&doc).map_err(|e| Failure::input(e.to_string()))
}

fn point_row(
    scene: &Scene,
    point: usize,
    values: Vec<String>,
    args: &SweepArgs,
    jobs: usize,
) -> Result<PointRow, Failure> {
    if args.run {
        let s = Twin::new(scene, &ControllerRegistry::builtin(), scene.seed)
            .map_err(Failure::input)?
            .run(|_| {});
        return Ok(PointRow {
            point,
            values,
            runs: 1,
            mean_safety_score: s.safety_score,
            std_safety_score: 0.0,
            mean_damage_j: s.damage_j,
            min_robot_safety_score: s
                .robots
                .iter()
                .map(|r| r.safety_score)
                .fold(f64::INFINITY, f64::min),
            runs_with_damage: usize::from(s.damage_j > 0.0),
            outside_boundaries_steps: s.checks.outside_boundaries_steps,
            too_close_pairs: s.checks.too_close_pairs,
            actuator_limit_steps: s.checks.actuator_limit_steps,
            min_pair_distance_m: s.min_pair_distance_m,
            may_run_without_barriers: s.may_run_without_barriers,
        });
    }
    let options = VerifyOptions {
        runs: args.runs.max(1),
        jobs,
        barriers: args.barriers,
    };
    let v =
        verify(scene, &ControllerRegistry::builtin(), &options, &|_| {}).map_err(Failure::input)?;
    Ok(PointRow {
        point,
        values,
        runs: v.runs,
        mean_safety_score: v.safety_score.mean,
        std_safety_score: v.safety_score.std,
        mean_damage_j: v.damage_j.mean,
        min_robot_safety_score: v
            .robots
            .iter()
            .map(|r| r.safety_score.mean)
            .fold(f64::INFINITY, f64::min),
        runs_with_damage: v.runs_with_damage,
        outside_boundaries_steps: v.checks.outside_boundaries_steps,
        too_close_pairs: v.checks.too_close_pairs,
        actuator_limit_steps: v.checks.actuator_limit_steps,
        min_pair_distance_m: v.min_pair_distance_m,
        may_run_without_barriers: v.may_run_without_barriers,
    })
}

pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    if args.scene.as_os_str() == "merge" {
        let (head, rows) = merge(&args.more)?;
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("recordings").join(format!("{}-sweep", head.scene)));
        return write_results(&out, &head, &rows);
    }
    let scene = Scene::load(&args.scene).map_err(Failure::input)?;
    let axes = axes(&args.sets)?;
    let points = grid(&axes);
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let range = match args.shard {
        Some(s) => shard_runs(points.len(), s.k, s.n),
        None => 0..points.len(),
    };
    let mut rows = Vec::with_capacity(range.len());
    for p in range {
        let text = with_values(&scene.source, &axes, &points[p])?;
        let label = format!("{} (sweep point {p})", scene.file.display());
        let point = Scene::parse(&text, &label)
            .map_err(|e| Failure::input(format!("sweep point {p}: {}", e.message)))?;
        let values = axes
            .iter()
            .zip(&points[p])
            .map(|(a, &i)| a.values[i].clone())
            .collect();
        rows.push(point_row(&point, p, values, args, jobs)?);
        eprintln!("  point {p} of {} done", points.len());
    }
    let head = SweepShard {
        format: FORMAT.to_string(),
        twin_version: env!("CARGO_PKG_VERSION").to_string(),
        scene: scene.name.clone(),
        scene_hash: scene.content_hash(),
        axes,
        points: points.len(),
        runs: args.runs.max(1),
        run_only: args.run,
        barriers: args.barriers,
        shard: args.shard.map_or([0, 1], |s| [s.k, s.n]),
        rows: Vec::new(),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("recordings").join(format!("{}-sweep", scene.name)));
    if let Some(s) = args.shard {
        let file = SweepShard { rows, ..head };
        let path = out.join(format!("sweep-shard-{}-of-{}.json", s.k, s.n));
        crate::verify::write(
            &path,
            &serde_json::to_string_pretty(&file).expect("shards serialize"),
        )?;
        println!(
            "twin sweep: shard {} of {} written to {}\n  merge: twin sweep merge {}",
            s.k,
            s.n,
            path.display(),
            out.display()
        );
        return Ok(());
    }
    write_results(&out, &head, &rows)
}

/// Puts a sweep's shards together (refusing missing, duplicate or
/// mismatched ones).
fn merge(paths: &[PathBuf]) -> Result<(SweepShard, Vec<PointRow>), Failure> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| Failure::input(format!("cannot read {}: {e}", p.display())))?
                .flatten()
                .map(|e| e.path())
                .filter(|f| {
                    f.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("sweep-shard-"))
                })
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    if files.is_empty() {
        return Err(Failure::input(
            "no sweep shards (sweep-shard-K-of-N.json) in the folders given",
        ));
    }
    let mut shards: Vec<SweepShard> = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f)
            .map_err(|e| Failure::input(format!("cannot read {}: {e}", f.display())))?;
        let s: SweepShard = serde_json::from_str(&text)
            .map_err(|e| Failure::input(format!("{} is not a sweep shard: {e}", f.display())))?;
        if s.format != FORMAT {
            return Err(Failure::input(format!(
                "{}: format {} is not {FORMAT}",
                f.display(),
                s.format
            )));
        }
        if let Some(first) = shards.first() {
            let same = (
                &s.scene_hash,
                &s.axes,
                s.points,
                s.runs,
                s.run_only,
                s.barriers,
                s.shard[1],
                &s.twin_version,
            ) == (
                &first.scene_hash,
                &first.axes,
                first.points,
                first.runs,
                first.run_only,
                first.barriers,
                first.shard[1],
                &first.twin_version,
            );
            if !same {
                return Err(Failure::input(format!(
                    "{} does not belong with the other shards (another scene, grid, run count, shard count or twin version)",
                    f.display()
                )));
            }
        }
        shards.push(s);
    }
    let n = shards[0].shard[1];
    let mut seen = vec![false; n];
    for s in &shards {
        let k = s.shard[0];
        if k >= n || seen[k] {
            return Err(Failure::input(format!(
                "sweep shard {k} of {n} is given twice or does not exist"
            )));
        }
        seen[k] = true;
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(Failure::input(format!("missing sweep shard {k} of {n}")));
    }
    let mut rows: Vec<PointRow> = shards.iter().flat_map(|s| s.rows.iter().cloned()).collect();
    rows.sort_by_key(|r| r.point);
    if rows.iter().map(|r| r.point).ne(0..shards[0].points) {
        return Err(Failure::input(
            "the shards do not hold every point of the grid once",
        ));
    }
    let mut head = shards.swap_remove(0);
    head.rows.clear();
    Ok((head, rows))
}

fn write_results(out: &Path, head: &SweepShard, rows: &[PointRow]) -> Result<(), Failure> {
    let mut csv = String::from("point");
    for a in &head.axes {
        csv.push(',');
        csv.push_str(&a.key);
    }
    csv.push_str(",runs,mean_safety_score,std_safety_score,mean_damage_j,min_robot_safety_score,runs_with_damage,outside_boundaries_steps,too_close_pairs,actuator_limit_steps,min_pair_distance_m,may_run_without_barriers\n");
    for r in rows {
        csv.push_str(&r.point.to_string());
        for v in &r.values {
            csv.push(',');
            // A value with commas (an array) is quoted, as CSV wants.
            if v.contains(',') {
                csv.push_str(&format!("\"{v}\""));
            } else {
                csv.push_str(v);
            }
        }
        csv.push_str(&format!(
            ",{},{},{},{},{},{},{},{},{},{},{}\n",
            r.runs,
            r.mean_safety_score,
            r.std_safety_score,
            r.mean_damage_j,
            r.min_robot_safety_score,
            r.runs_with_damage,
            r.outside_boundaries_steps,
            r.too_close_pairs,
            r.actuator_limit_steps,
            r.min_pair_distance_m
                .map_or(String::new(), |d| d.to_string()),
            r.may_run_without_barriers
        ));
    }
    crate::verify::write(&out.join("sweep.csv"), &csv)?;
    let full = SweepShard {
        rows: rows.to_vec(),
        shard: [0, 1],
        ..head.clone()
    };
    crate::verify::write(
        &out.join("sweep.json"),
        &serde_json::to_string_pretty(&full).expect("serializes"),
    )?;
    crate::plot::sweep(&out.join("sweep.png"), head, rows)?;
    println!(
        "twin sweep: {} ({} points{}): {}, {}, {}",
        head.scene,
        rows.len(),
        if head.run_only {
            ", one run each".to_string()
        } else {
            format!(", {} runs each", head.runs)
        },
        out.join("sweep.csv").display(),
        out.join("sweep.json").display(),
        out.join("sweep.png").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_split_outside_brackets_and_the_grid_is_every_combination() {
        assert_eq!(split_values("10,50, 100"), ["10", "50", "100"]);
        assert_eq!(
            split_values("[0.001,0.001,0.01],[0.004,0.004,0.02]"),
            ["[0.001,0.001,0.01]", "[0.004,0.004,0.02]"]
        );
        let a = axes(&[
            "safety.gain=10,50".into(),
            "noise.enabled=true,false,true".into(),
        ])
        .unwrap();
        let g = grid(&a);
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], [0, 0]);
        assert_eq!(g[1], [0, 1]);
        assert_eq!(g[5], [1, 2]);
        assert!(axes(&["safety.gain".into()]).is_err());
        assert!(axes(&["safety.gain=1,[".into()]).is_err());
    }

    #[test]
    fn values_are_set_in_the_scene_text() {
        let a = axes(&[
            "safety.gain=50".into(),
            "noise.observation_std=[0.1,0.2,0.3]".into(),
        ])
        .unwrap();
        let text = with_values(
            "duration_s = 1.0\n[safety]\nprofile = \"rps\"\n",
            &a,
            &[0, 0],
        )
        .unwrap();
        let t: toml::Table = text.parse().unwrap();
        assert_eq!(t["safety"]["gain"].as_integer(), Some(50));
        assert_eq!(t["safety"]["profile"].as_str(), Some("rps"));
        assert_eq!(t["noise"]["observation_std"].as_array().unwrap().len(), 3);
    }
}
