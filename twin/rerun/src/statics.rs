//! What a recording shows at every time: the arena, obstacles, chargers,
//! the scene file, and the styles (colours, sizes, series names) of what is
//! logged per step.

use re_sdk::RecordingStream;
use re_sdk_types::archetypes::{
    Arrows2D, Ellipses2D, LineStrips2D, Points2D, SeriesLines, TextDocument, Transform3D,
};
use re_sdk_types::components::Color;
use twin_core::scene::RobotKind;
use twin_record::schema::{ObstacleInfo, RobotInfo, RunInfo};

use crate::error::RerunError;
use crate::paths;
use crate::style;

/// Stage names, in pipeline order (the series of [`paths::STAGE_TIMES`]).
#[must_use]
pub fn stages() -> [&'static str; 6] {
    twin_core::pipeline::Stage::ALL.map(twin_core::pipeline::Stage::name)
}

fn f2(p: [f64; 2]) -> [f32; 2] {
    [p[0] as f32, p[1] as f32]
}

/// A circle through 33 points (closed).
fn circle(c: [f64; 2], r: f64) -> Vec<[f32; 2]> {
    (0..=32)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 32.0;
            f2([c[0] + r * a.cos(), c[1] + r * a.sin()])
        })
        .collect()
}

fn label(r: &RobotInfo) -> String {
    match r.kind {
        RobotKind::Virtual => r.id.to_string(),
        RobotKind::Physical => format!("{} (physical)", r.id),
    }
}

/// The series name of robot `r`.
#[must_use]
pub fn series_name(r: &RobotInfo) -> String {
    format!("robot {}", r.id)
}

/// Half the safety distance drawn around the robots (m): the one the run's
/// filter used (recorded in its run info), else the checks' too-close
/// distance (barriers off).
#[must_use]
pub fn safety_radius_m(info: &RunInfo) -> f64 {
    0.5 * info
        .safety
        .effective
        .as_ref()
        .map_or(info.checks.too_close_m, |e| e.safety_distance_m)
}

/// Logs everything static of the run `info`.
///
/// # Errors
/// rerun refuses a log call.
pub fn log_statics(
    rec: &RecordingStream,
    info: &RunInfo,
    scene_text: &str,
) -> Result<(), RerunError> {
    // The 2D view draws y down; the arena's y is up.
    rec.log_static("arena", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
    let b = info.arena.boundary;
    let rect = [
        [b[0], b[2]],
        [b[1], b[2]],
        [b[1], b[3]],
        [b[0], b[3]],
        [b[0], b[2]],
    ]
    .map(f2);
    rec.log_static(
        paths::BOUNDARY,
        &LineStrips2D::new([rect])
            .with_radii([if info.arena.walls { 0.01 } else { 0.003 }])
            .with_colors([style::BOUNDARY]),
    )?;
    if !info.obstacles.is_empty() {
        let strips: Vec<Vec<[f32; 2]>> = info
            .obstacles
            .iter()
            .map(|o| match o {
                ObstacleInfo::Segment { a, b } => vec![f2(*a), f2(*b)],
                ObstacleInfo::Polygon { points } => {
                    let mut s: Vec<[f32; 2]> = points.iter().copied().map(f2).collect();
                    s.extend(s.first().copied());
                    s
                }
                ObstacleInfo::Point { p, radius_m } => circle(*p, *radius_m),
            })
            .collect();
        rec.log_static(
            paths::OBSTACLES,
            &LineStrips2D::new(strips)
                .with_radii([0.006])
                .with_colors([style::OBSTACLE]),
        )?;
    }
    if !info.chargers.is_empty() {
        rec.log_static(
            paths::CHARGERS,
            &Points2D::new(info.chargers.iter().copied().map(f2))
                .with_radii([style::CHARGER_RADIUS_M])
                .with_colors([style::CHARGER])
                .with_labels((0..info.chargers.len()).map(|k| format!("charger {k}"))),
        )?;
    }
    rec.log_static(paths::SCENE, &TextDocument::new(scene_text))?;

    let colors: Vec<Color> = info.robots.iter().map(|r| style::robot(r.id)).collect();
    let radius = (0.5 * info.model.diameter_m) as f32;
    rec.log_static(
        paths::ROBOTS,
        &Points2D::update_fields()
            .with_radii([radius])
            .with_colors(colors.clone())
            .with_labels(info.robots.iter().map(label))
            .with_show_labels(true),
    )?;
    rec.log_static(
        paths::HEADINGS,
        &Arrows2D::update_fields()
            .with_colors([Color::BLACK])
            .with_radii([0.004]),
    )?;
    rec.log_static(
        paths::OBSERVED,
        &Points2D::update_fields()
            .with_radii([0.006])
            .with_colors([style::OBSERVED]),
    )?;
    let r = safety_radius_m(info) as f32;
    rec.log_static(
        paths::SAFETY,
        &Ellipses2D::update_fields()
            .with_half_sizes([[r, r]])
            .with_line_radii([0.002])
            .with_colors(
                info.robots
                    .iter()
                    .map(|r| style::robot_translucent(r.id, 140)),
            ),
    )?;
    rec.log_static(
        paths::NOMINAL,
        &Arrows2D::update_fields()
            .with_colors([style::NOMINAL])
            .with_radii([0.004]),
    )?;
    rec.log_static(
        paths::SAFE,
        &Arrows2D::update_fields()
            .with_colors([style::SAFE])
            .with_radii([0.004]),
    )?;
    rec.log_static(
        paths::CONTACTS,
        &Points2D::update_fields()
            .with_radii([0.012])
            .with_colors([style::CONTACT]),
    )?;
    rec.log_static(
        paths::IMPULSES,
        &Arrows2D::update_fields()
            .with_colors([style::CONTACT])
            .with_radii([0.004]),
    )?;
    rec.log_static(
        paths::ACTIVE,
        &LineStrips2D::update_fields()
            .with_colors([style::ACTIVE])
            .with_radii([0.005]),
    )?;
    let names: Vec<String> = info.robots.iter().map(series_name).collect();
    for path in [paths::DAMAGE, paths::SAFETY_SCORE, paths::DEVIATION] {
        rec.log_static(
            path,
            &SeriesLines::new()
                .with_names(names.clone())
                .with_colors(colors.clone()),
        )?;
    }
    rec.log_static(paths::STAGE_TIMES, &SeriesLines::new().with_names(stages()))?;
    Ok(())
}
