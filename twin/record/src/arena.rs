//! The static scene for Foxglove's 3D panel: a `foxglove.SceneUpdate` with
//! the arena boundary, obstacles and chargers, written once at the start.

use serde_json::{Value, json};

use crate::schema::{FRAME_ID, ObstacleInfo, RunInfo};

fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({ "r": r, "g": g, "b": b, "a": a })
}

fn identity(x: f64, y: f64, z: f64) -> Value {
    json!({
        "position": { "x": x, "y": y, "z": z },
        "orientation": { "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 },
    })
}

/// A `LINE_STRIP` (0) or `LINE_LOOP` (1) through `points`.
fn line(kind: u8, points: &[[f64; 2]], thickness_m: f64, color: Value) -> Value {
    let pts: Vec<Value> = points
        .iter()
        .map(|p| json!({ "x": p[0], "y": p[1], "z": 0.0 }))
        .collect();
    json!({
        "type": kind,
        "pose": identity(0.0, 0.0, 0.0),
        "thickness": thickness_m,
        "scale_invariant": false,
        "points": pts,
        "color": color,
        "colors": [],
        "indices": [],
    })
}

fn disc(p: [f64; 2], radius_m: f64, height_m: f64, color: Value) -> Value {
    json!({
        "pose": identity(p[0], p[1], 0.5 * height_m),
        "size": { "x": 2.0 * radius_m, "y": 2.0 * radius_m, "z": height_m },
        "bottom_scale": 1.0,
        "top_scale": 1.0,
        "color": color,
    })
}

/// The `foxglove.SceneUpdate` of the run's static world.
#[must_use]
pub fn scene_update(info: &RunInfo) -> Value {
    let b = info.arena.boundary;
    let corners = [[b[0], b[2]], [b[1], b[2]], [b[1], b[3]], [b[0], b[3]]];
    let boundary = if info.arena.walls {
        line(1, &corners, 0.02, color(0.25, 0.25, 0.25, 1.0))
    } else {
        line(1, &corners, 0.005, color(0.5, 0.5, 0.5, 1.0))
    };
    let mut lines = vec![boundary];
    let mut cylinders = Vec::new();
    let obstacle = color(0.55, 0.35, 0.2, 1.0);
    for o in &info.obstacles {
        match o {
            ObstacleInfo::Segment { a, b } => {
                lines.push(line(0, &[*a, *b], 0.01, obstacle.clone()))
            }
            ObstacleInfo::Polygon { points } => lines.push(line(1, points, 0.01, obstacle.clone())),
            ObstacleInfo::Point { p, radius_m } => {
                cylinders.push(disc(*p, *radius_m, 0.05, obstacle.clone()));
            }
        }
    }
    for c in &info.chargers {
        cylinders.push(disc(c.position, 0.05, 0.002, color(0.95, 0.8, 0.1, 0.8)));
    }
    json!({
        "deletions": [],
        "entities": [{
            "timestamp": { "sec": 0, "nsec": 0 },
            "frame_id": FRAME_ID,
            "id": "arena",
            "lifetime": { "sec": 0, "nsec": 0 },
            "frame_locked": true,
            "metadata": [
                { "key": "scene", "value": info.scene.name },
                { "key": "seed", "value": info.seed.to_string() },
            ],
            "arrows": [],
            "cubes": [],
            "spheres": [],
            "cylinders": cylinders,
            "lines": lines,
            "triangles": [],
            "texts": [],
            "models": [],
        }],
    })
}
