//! The scene a script runs in: the world (arena, obstacles, chargers,
//! model, safety, noise, damage) from a scene file or the testbed's
//! defaults, with the robots the script's `Robotarium(...)` asks for.

use std::path::{Path, PathBuf};

use twin_core::checks::ApiGeneration;
use twin_core::scene::{Scene, SceneError};

use crate::protocol::Init;

/// The testbed simulator's time step (s): scripts step at this rate.
pub const RPS_TIME_STEP_S: f64 = 0.033;

/// The testbed simulator's arena `[x_min, x_max, y_min, y_max]` (m).
pub const RPS_BOUNDARIES: [f64; 4] = [-1.6, 1.6, -1.0, 1.0];

/// The world of a script run, checked.
#[derive(Debug, Clone)]
pub struct World {
    /// Where it came from (`<testbed v2>` for the defaults).
    pub file: PathBuf,
    /// Its TOML text.
    pub source: String,
    /// The world resolved on its own (no robots).
    pub scene: Scene,
}

impl World {
    /// The testbed's arena and the robot profile of `api` (v1: GRITSBot X
    /// constants, V2: base length 0.11 m), the rps barrier profile, the
    /// twin's default noise, and the simulator's time step.
    #[must_use]
    pub fn testbed(api: ApiGeneration) -> Self {
        let profile = match api {
            ApiGeneration::V1 => "gritsbot-x",
            ApiGeneration::V2 => "gritsbot-x-v2",
        };
        let [x0, x1, y0, y1] = RPS_BOUNDARIES;
        let source = format!(
            "# The testbed's arena and robots, as its simulator (rps {api}) has them.\n\
             dt_s = {RPS_TIME_STEP_S}\n\n\
             [arena]\nboundary = [{x0:?}, {x1:?}, {y0:?}, {y1:?}]\n\n\
             [model]\nprofile = \"{profile}\"\n\n\
             [safety]\nprofile = \"rps\"\n"
        );
        let file = PathBuf::from(format!("<testbed {api}>"));
        let scene = Scene::parse_environment(&source, &file).expect("the default world is valid");
        Self {
            file,
            source,
            scene,
        }
    }

    /// A world from a scene file: its `[[robots]]`, `[controller]`,
    /// `[network]` and `duration_s` are ignored (the script decides them);
    /// a time step it leaves unset is the simulator's 0.033 s.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let source = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path.to_path_buf(),
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot read the scene file: {e}"),
            source_line: String::new(),
        })?;
        let scene = Scene::parse_environment(&source, path)?;
        Ok(Self {
            file: path.to_path_buf(),
            source,
            scene,
        })
    }

    /// The scene of one run: this world with the robots of `init` (ids
    /// `0..N`, at `init.poses`), its obstacles as walls, the distance
    /// sensors if asked for, and `duration_s`. The text is what the
    /// run's log carries as its scene.
    pub fn compose(&self, name: &str, duration_s: f64, init: &Init) -> Result<Scene, String> {
        let mut doc: toml::Table = self
            .source
            .parse()
            .map_err(|e| format!("{}: {e}", self.file.display()))?;
        for key in ["robots", "controller", "network"] {
            doc.remove(key);
        }
        doc.insert("name".into(), name.into());
        // The run's own seed (any u64) goes to the twin and the run info;
        // TOML integers stop at i64, so the scene keeps the world's.
        doc.insert("duration_s".into(), duration_s.into());
        doc.entry("dt_s").or_insert(RPS_TIME_STEP_S.into());
        if !init.obstacles.is_empty() {
            let list = doc
                .entry("obstacles")
                .or_insert(toml::Value::Array(Vec::new()));
            if let toml::Value::Array(list) = list {
                for seg in &init.obstacles {
                    let mut t = toml::Table::new();
                    t.insert(
                        "segment".into(),
                        toml::Value::Array(seg.iter().map(|p| point(*p)).collect()),
                    );
                    list.push(toml::Value::Table(t));
                }
            }
        }
        if init.use_distance_sensors {
            let sensors = doc
                .entry("sensors")
                .or_insert(toml::Value::Table(toml::Table::new()));
            if let toml::Value::Table(t) = sensors {
                t.insert("enabled".into(), true.into());
            }
        }
        let robots = init
            .poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut t = toml::Table::new();
                t.insert("id".into(), toml::Value::Integer(i as i64));
                t.insert(
                    "pose".into(),
                    toml::Value::Array(p.iter().map(|v| (*v).into()).collect()),
                );
                toml::Value::Table(t)
            })
            .collect();
        doc.insert("robots".into(), toml::Value::Array(robots));
        let mut controller = toml::Table::new();
        controller.insert("script".into(), toml::Value::Table(toml::Table::new()));
        doc.insert("controller".into(), toml::Value::Table(controller));
        let text = format!(
            "# The scene of a script run: the world of {} with the script's robots.\n{}",
            self.file.display(),
            toml::to_string(&doc).map_err(|e| e.to_string())?
        );
        Scene::parse(&text, format!("{name}.scene.toml")).map_err(|e| {
            // Errors here are about the script's robots: say so without
            // pointing into generated text.
            format!("the script's robots do not fit the world: {}", e.message)
        })
    }
}

fn point(p: [f64; 2]) -> toml::Value {
    toml::Value::Array(vec![p[0].into(), p[1].into()])
}
