//! Scene and frame -> shape lists, in painter's order: floor, floor image, grid, chargers,
//! obstacles, walls, reference markers (static); trails, safety and barrier overlays,
//! robots, contact flashes (per frame, world layer); labels and time (screen layer).

use crate::aruco::marker_code;
use crate::error::Result;
use crate::font::FontAtlas;
use crate::options::Overlays;
use crate::scene::{Color, FrameState, Obstacle, RobotState, SceneStatic};
use crate::shapes::{MeshVertex, ShapeList, fill_polygon};
use crate::view::Projection;

/// Colours of the picture.
pub mod palette {
    use crate::scene::Color;
    pub const BACKGROUND: Color = Color::rgb(38, 42, 50);
    pub const FLOOR: Color = Color::rgb(232, 232, 226);
    pub const GRID: Color = Color::rgb(212, 212, 204);
    pub const WALL: Color = Color::rgb(72, 74, 82);
    pub const OBSTACLE: Color = Color::rgb(128, 128, 140);
    pub const OBSTACLE_EDGE: Color = Color::rgb(64, 64, 76);
    pub const CHARGER: Color = Color::rgba(250, 210, 80, 210);
    pub const CHARGER_EDGE: Color = Color::rgb(190, 140, 20);
    pub const OUTLINE: Color = Color::rgb(36, 36, 40);
    pub const WHEEL: Color = Color::rgb(28, 28, 30);
    pub const LED_OFF: Color = Color::rgb(70, 70, 74);
    pub const VIRTUAL_EDGE: Color = Color::rgb(20, 120, 230);
    pub const SAFETY: Color = Color::rgba(70, 100, 170, 170);
    pub const BARRIER: Color = Color::rgba(255, 140, 0, 230);
    pub const CONTACT: Color = Color::rgb(230, 30, 30);
    pub const LABEL_BACK: Color = Color::rgba(20, 20, 24, 190);
    pub const LABEL_TEXT: Color = Color::WHITE;
}

/// Font faces in the atlas, by index.
pub const FACE_LABEL: usize = 0;
pub const FACE_TIME: usize = 1;

/// Pixel sizes of the two faces for an image `height_px` tall.
#[must_use]
pub fn font_sizes_px(height_px: u32) -> [f32; 2] {
    let h = height_px as f32;
    [
        (h / 48.0).round().clamp(9.0, 64.0),
        (h / 30.0).round().clamp(11.0, 96.0),
    ]
}

/// The static part of the world layer.
#[derive(Debug, Default, Clone)]
pub struct StaticLayer {
    /// The floor rectangle, as plain triangles (the cheapest way to cover most pixels).
    pub floor: Vec<MeshVertex>,
    pub under: ShapeList,
    pub fills: Vec<MeshVertex>,
    pub over: ShapeList,
}

fn mix(a: Color, b: Color, t: f64) -> Color {
    let m = |x: u8, y: u8| {
        (f64::from(x) + (f64::from(y) - f64::from(x)) * t.clamp(0.0, 1.0)).round() as u8
    };
    Color::rgba(m(a.r, b.r), m(a.g, b.g), m(a.b, b.b), m(a.a, b.a))
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// Builds the static layer; errors on reference markers that are not in the dictionary.
pub fn static_layer(scene: &SceneStatic, proj: &Projection) -> Result<StaticLayer> {
    let px = proj.m_per_px;
    let mut layer = StaticLayer::default();
    let a = &scene.arena;
    let corners = [
        [a.x_min_m, a.y_min_m],
        [a.x_max_m, a.y_min_m],
        [a.x_max_m, a.y_max_m],
        [a.x_min_m, a.y_max_m],
    ];
    fill_polygon(&mut layer.floor, &corners, 0.0, palette::FLOOR);
    let u = &mut layer.under;
    if let Some(img) = &scene.floor_image {
        let r = &img.world_rect;
        u.image(r.centre_m(), [0.5 * r.width_m(), 0.5 * r.height_m()]);
    }
    // 0.5 m grid.
    let step = 0.5;
    let mut x = (a.x_min_m / step).ceil() * step;
    while x <= a.x_max_m + 1e-9 {
        u.segment([x, a.y_min_m], [x, a.y_max_m], px, palette::GRID);
        x += step;
    }
    let mut y = (a.y_min_m / step).ceil() * step;
    while y <= a.y_max_m + 1e-9 {
        u.segment([a.x_min_m, y], [a.x_max_m, y], px, palette::GRID);
        y += step;
    }
    for c in scene
        .chargers
        .iter()
        .filter(|c| finite2(c.centre_m) && c.side_m > 0.0)
    {
        let h = 0.5 * c.side_m;
        u.rect(c.centre_m, 0.0, [h, h], 0.15 * h, palette::CHARGER_EDGE);
        u.rect(
            c.centre_m,
            0.0,
            [h - 2.0 * px, h - 2.0 * px],
            0.15 * h,
            palette::CHARGER,
        );
        u.disc(c.centre_m, 0.3 * h, palette::CHARGER_EDGE);
    }
    let o = &mut layer.over;
    for ob in &scene.obstacles {
        match ob {
            Obstacle::Polygon { vertices_m } => {
                // Not simple, too short or not finite: nothing drawn.
                if !fill_polygon(&mut layer.fills, vertices_m, 0.0, palette::OBSTACLE) {
                    continue;
                }
                for (i, p) in vertices_m.iter().enumerate() {
                    let next = vertices_m[(i + 1) % vertices_m.len()];
                    o.segment(*p, next, 2.0 * px, palette::OBSTACLE_EDGE);
                }
            }
            Obstacle::Circle { centre_m, radius_m } if finite2(*centre_m) && *radius_m > 0.0 => {
                o.disc(*centre_m, *radius_m, palette::OBSTACLE_EDGE);
                o.disc(*centre_m, (radius_m - 2.0 * px).max(0.0), palette::OBSTACLE);
            }
            Obstacle::Segment {
                a_m,
                b_m,
                thickness_m,
            } if finite2(*a_m) && finite2(*b_m) => {
                o.segment(*a_m, *b_m, thickness_m.max(px), palette::OBSTACLE_EDGE);
            }
            _ => {}
        }
    }
    for w in scene
        .walls
        .iter()
        .filter(|w| finite2(w.a_m) && finite2(w.b_m))
    {
        o.segment(w.a_m, w.b_m, w.thickness_m.max(px), palette::WALL);
    }
    // Reference markers sit on the boundary: draw them over the walls.
    for m in &scene.reference_markers {
        let code = marker_code(m.id)?;
        if finite2(m.centre_m) && m.side_m > 0.0 && m.up_rad.is_finite() {
            let q = m.side_m * 4.0 / 6.0;
            o.rect(m.centre_m, m.up_rad, [q, q], 0.0, Color::WHITE);
            o.marker(m.centre_m, m.up_rad, m.side_m, code, 1.0);
        }
    }
    Ok(layer)
}

/// Counts of what could not be drawn.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Skipped {
    /// Robots with a non-finite pose (not drawn).
    pub robots: u32,
    /// Robots whose marker id is not in DICT_4X4_100 (drawn without a marker).
    pub markers: u32,
}

/// Per-frame world shapes and screen shapes.
pub fn frame_layers(
    scene: &SceneStatic,
    frame: &FrameState,
    overlays: &Overlays,
    proj: &Projection,
    font: &FontAtlas,
    world: &mut ShapeList,
    screen: &mut ShapeList,
) -> Skipped {
    world.clear();
    screen.clear();
    let px = proj.m_per_px;
    let mut skipped = Skipped::default();
    let robots: Vec<&RobotState> = frame
        .robots
        .iter()
        .filter(|r| {
            let ok = r.pose.is_finite();
            skipped.robots += u32::from(!ok);
            ok
        })
        .collect();
    let radius = 0.5 * scene.robot_diameter_m;
    if overlays.trails {
        for r in &robots {
            let pts: Vec<[f64; 2]> = r
                .trail_m
                .iter()
                .copied()
                .chain(std::iter::once([r.pose.x_m, r.pose.y_m]))
                .filter(|p| finite2(*p))
                .collect();
            let n = pts.len().max(2) as f64;
            for (i, w) in pts.windows(2).enumerate() {
                let c = mix(
                    palette::FLOOR,
                    r.color,
                    0.25 + 0.6 * (i as f64 + 1.0) / (n - 1.0),
                );
                world.segment(w[0], w[1], 2.0 * px, c);
            }
        }
    }
    // Robots and what surrounds them sit at the robots' top height (parallax in the camera).
    world.z_m = scene.robot_height_m;
    for r in &robots {
        let c = [r.pose.x_m, r.pose.y_m];
        if overlays.safety_radius && r.safety_radius_m.is_finite() && r.safety_radius_m > 0.0 {
            world.ring(c, r.safety_radius_m, 1.5 * px, palette::SAFETY, 0, 0.0);
        }
        if overlays.barrier_active && r.barrier_active {
            world.ring(
                c,
                radius + 3.0 * px,
                3.0 * px,
                palette::BARRIER,
                0,
                5.0 * px,
            );
        }
    }
    skipped.markers += crate::robots::draw_robots(world, &robots, scene, px);
    if overlays.contacts {
        let touching: Vec<&&RobotState> = robots.iter().filter(|r| r.in_contact).collect();
        for r in &touching {
            let c = [r.pose.x_m, r.pose.y_m];
            world.ring(c, radius + 2.0 * px, 2.5 * px, palette::CONTACT, 0, 0.0);
        }
        let points = || {
            touching
                .iter()
                .flat_map(|r| r.contact_points_m.iter())
                .filter(|p| finite2(**p))
        };
        for p in points() {
            world.glow(*p, 14.0 * px, palette::CONTACT);
        }
        for p in points() {
            world.disc(*p, 2.5 * px, palette::CONTACT);
        }
    }
    world.z_m = 0.0;
    if overlays.ids {
        // Backdrops first, then all glyphs: two draws however many robots.
        let mut labels = Vec::with_capacity(robots.len());
        for r in &robots {
            let Some(uv) = proj.world_to_pixel([r.pose.x_m, r.pose.y_m, scene.robot_height_m])
            else {
                continue;
            };
            let text = r.id.to_string();
            let h = font.faces[FACE_LABEL].line_height_px;
            let w = font.text_width_px(FACE_LABEL, &text);
            let r_px = radius / px;
            let tl = [uv[0] + 0.7 * r_px, uv[1] - 0.7 * r_px - h];
            let centre = [tl[0] + 0.5 * w, tl[1] + 0.5 * h];
            screen.rect(
                centre,
                0.0,
                [0.5 * w + 3.0, 0.5 * h],
                3.0,
                palette::LABEL_BACK,
            );
            labels.push((tl, text));
        }
        for (tl, text) in &labels {
            font.push_text(screen, FACE_LABEL, *tl, text, palette::LABEL_TEXT);
        }
    }
    if overlays.time && frame.time_s.is_finite() {
        let text = format!("t = {:.2} s", frame.time_s);
        let h = font.faces[FACE_TIME].line_height_px;
        let w = font.text_width_px(FACE_TIME, &text);
        let tl = [12.0, 8.0];
        screen.rect(
            [tl[0] + 0.5 * w, tl[1] + 0.5 * h],
            0.0,
            [0.5 * w + 8.0, 0.5 * h + 3.0],
            5.0,
            palette::LABEL_BACK,
        );
        font.push_text(screen, FACE_TIME, tl, &text, palette::LABEL_TEXT);
    }
    skipped
}
