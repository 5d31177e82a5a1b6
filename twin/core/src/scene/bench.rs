//! Bench scenes: the one generator of the scenes the twin's benches run.
//!
//! The robots are twin-barrier's [`CrossingCrowd`] (a grid, each robot driving
//! to its mirror position through the centre, the barrier bench's crowd);
//! [`CrowdScene`] writes it as scene TOML with the `go_to` controller. Used by
//! `cargo bench -p twin-core --bench steps` and `--bench safety` and by
//! `cargo bench -p twin-record --bench overhead`, so they measure the same crowd.

use std::fmt::Write;

pub use twin_barrier::bench::CrossingCrowd;

use super::{Scene, SceneError};

/// A crossing crowd as a scene: the crowd's poses, its walls as the arena
/// boundary, its goals for the `go_to` controller.
#[derive(Clone, Debug)]
pub struct CrowdScene<'a> {
    /// The robots, their goals and the walls.
    pub crowd: &'a CrossingCrowd,
    /// The scene's `name` (`None`: the default).
    pub name: Option<&'a str>,
    /// Simulated time (s).
    pub duration_s: f64,
    /// The run's seed.
    pub seed: u64,
    /// The lines of the `[safety]` table, e.g. `enabled = false`.
    pub safety: &'a str,
}

impl CrowdScene<'_> {
    /// The scene as TOML.
    #[must_use]
    pub fn toml(&self) -> String {
        let mut s = String::new();
        if let Some(name) = self.name {
            let _ = writeln!(s, "name = \"{name}\"");
        }
        let b = self.crowd.boundary;
        let _ = write!(
            s,
            "duration_s = {}\nseed = {}\n[arena]\nboundary = [{}, {}, {}, {}]\n[safety]\n{}\n",
            self.duration_s,
            self.seed,
            b.x_min_m,
            b.x_max_m,
            b.y_min_m,
            b.y_max_m,
            self.safety.trim_end()
        );
        for (i, p) in self.crowd.poses.iter().enumerate() {
            let _ = writeln!(
                s,
                "[[robots]]\nid = {i}\npose = [{}, {}, {}]",
                p[0], p[1], p[2]
            );
        }
        let goals: Vec<String> = self
            .crowd
            .goals
            .iter()
            .map(|g| format!("[{}, {}]", g[0], g[1]))
            .collect();
        let _ = writeln!(s, "[controller.go_to]\ngoals = [{}]", goals.join(", "));
        s
    }

    /// The scene, parsed (`file` names it in errors).
    ///
    /// # Errors
    /// Where the `safety` lines are not a valid `[safety]` table.
    pub fn scene(&self, file: &str) -> Result<Scene, SceneError> {
        Scene::parse(&self.toml(), file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crowd_scene_has_the_crowds_robots_goals_and_walls() {
        let crowd = CrossingCrowd::new(12, 0.25, 1.6);
        let scene = CrowdScene {
            crowd: &crowd,
            name: Some("crowd"),
            duration_s: 2.0,
            seed: 3,
            safety: "enabled = false",
        }
        .scene("crowd.toml")
        .unwrap();
        assert_eq!(scene.name, "crowd");
        assert_eq!(scene.seed, 3);
        assert!(!scene.safety.enabled);
        assert_eq!(scene.robots.len(), 12);
        for (r, p) in scene.robots.iter().zip(&crowd.poses) {
            assert_eq!(r.pose, *p);
        }
        let b = crowd.boundary;
        assert_eq!(
            scene.arena.boundary,
            [b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m]
        );
    }
}
