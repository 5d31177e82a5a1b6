//! The harness of the scene outcome tests: run a bundled scene with its
//! own seed, keep its trajectory, and check what every scene must meet.

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::{RunSummary, Twin};
use twin_core::scene::Scene;

/// Slack on `D_s` (m): what one frame of camera noise (2 mm per axis) and
/// the 30 Hz step can take.
pub const DS_TOLERANCE_M: f64 = 0.005;

pub fn scenes_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

/// A finished run: the summary and, per step, the true poses after the
/// physics and the applied commands.
pub struct Run {
    pub scene: Scene,
    pub summary: RunSummary,
    pub poses: Vec<Vec<[f64; 3]>>,
    pub applied: Vec<Vec<[f64; 2]>>,
}

impl Run {
    pub fn of(name: &str) -> Run {
        let scene = Scene::load(scenes_dir().join(format!("{name}.toml")))
            .unwrap_or_else(|e| panic!("{e}"));
        let mut twin = Twin::new(&scene, &ControllerRegistry::builtin(), scene.seed)
            .unwrap_or_else(|e| panic!("{e}"));
        let (mut poses, mut applied) = (Vec::new(), Vec::new());
        let summary = twin.run(|r| {
            poses.push(r.poses_after.clone());
            applied.push(r.applied.clone());
        });
        assert_eq!(summary.steps, scene.steps(), "{name} ran to its end");
        Run {
            scene,
            summary,
            poses,
            applied,
        }
    }

    pub fn last(&self) -> &[[f64; 3]] {
        self.poses.last().expect("at least one step")
    }

    pub fn step_at(&self, time_s: f64) -> usize {
        ((time_s / self.scene.dt_s).round() as usize).min(self.poses.len() - 1)
    }

    pub fn positions(&self, step: usize) -> Vec<[f64; 2]> {
        self.poses[step].iter().map(|p| [p[0], p[1]]).collect()
    }

    /// Zero damage and no pair closer than the scene's `D_s`.
    #[track_caller]
    pub fn assert_safe(&self) {
        let s = &self.summary;
        let ds = self
            .scene
            .safety
            .safety_distance_m
            .unwrap_or(self.scene.model.diameter_m);
        let min = s.min_pair_distance_m.unwrap_or(f64::INFINITY);
        eprintln!(
            "{}: damage {:.2e} J, closest pair {min:.4} m (D_s {ds} m), safety {:?}",
            self.scene.name, s.damage_j, s.safety.status_steps
        );
        assert_eq!(s.damage_j, 0.0, "{}: robots collided", self.scene.name);
        assert!(
            min >= ds - DS_TOLERANCE_M,
            "{}: a pair came {min:.4} m close, D_s = {ds}",
            self.scene.name
        );
    }
}

pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The `key` of the scene's `[controller.<name>]` table.
pub fn param(scene: &Scene, key: &str) -> toml::Value {
    let doc: toml::Table = scene.source.parse().expect("scene parses");
    doc["controller"][&scene.controller.name][key].clone()
}

pub fn points(v: &toml::Value) -> Vec<[f64; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_float().unwrap(), p[1].as_float().unwrap()])
        .collect()
}

pub fn centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let k = 1.0 / p.len() as f64;
    p.iter()
        .fold([0.0, 0.0], |s, q| [s[0] + k * q[0], s[1] + k * q[1]])
}

/// The largest distance from a robot to the group's centroid (m).
pub fn spread(p: &[[f64; 2]]) -> f64 {
    let c = centroid(p);
    p.iter().map(|q| dist(*q, c)).fold(0.0, f64::max)
}
