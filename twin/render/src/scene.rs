//! The renderer's input: the static scene ([`SceneStatic`]) and one frame's state
//! ([`FrameState`]). All lengths in metres, angles in radians, in the arena (world) frame:
//! x to the right along the long side, y up along the short side, z up out of the floor.

/// An 8-bit sRGB colour with straight (not premultiplied) alpha.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Color {
    pub r: u8,
    pub g: u8,
    pub b: u8,
    pub a: u8,
}

impl Color {
    pub const BLACK: Color = Color::rgb(0, 0, 0);
    pub const WHITE: Color = Color::rgb(255, 255, 255);
    /// A switched-off LED (drawn as dark glass).
    pub const OFF: Color = Color::rgba(0, 0, 0, 0);

    #[must_use]
    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color { r, g, b, a: 255 }
    }

    #[must_use]
    pub const fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
        Color { r, g, b, a }
    }

    /// The colour in linear light, straight alpha, as the shaders blend it.
    #[must_use]
    pub fn to_linear(self) -> [f32; 4] {
        fn lin(c: u8) -> f32 {
            let c = f32::from(c) / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        }
        [
            lin(self.r),
            lin(self.g),
            lin(self.b),
            f32::from(self.a) / 255.0,
        ]
    }

    /// The same colour with its alpha scaled by `factor` (clamped to 0..=1).
    #[must_use]
    pub fn fade(self, factor: f64) -> Color {
        let a = (f64::from(self.a) * factor.clamp(0.0, 1.0)).round() as u8;
        Color { a, ..self }
    }

    /// The colour of robot `id` (its scene id): the twin's one palette
    /// (`twin_style::robot_rgb`), the same in rerun.
    #[must_use]
    pub fn palette(id: u32) -> Color {
        let [r, g, b] = twin_style::robot_rgb(id);
        Color::rgb(r, g, b)
    }
}

/// An axis-aligned rectangle in the world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RectM {
    pub x_min_m: f64,
    pub x_max_m: f64,
    pub y_min_m: f64,
    pub y_max_m: f64,
}

impl RectM {
    /// The Robotarium arena, x in [-1.6, 1.6], y in [-1, 1].
    pub const ROBOTARIUM: RectM = RectM {
        x_min_m: -1.6,
        x_max_m: 1.6,
        y_min_m: -1.0,
        y_max_m: 1.0,
    };

    #[must_use]
    pub fn width_m(&self) -> f64 {
        self.x_max_m - self.x_min_m
    }

    #[must_use]
    pub fn height_m(&self) -> f64 {
        self.y_max_m - self.y_min_m
    }

    #[must_use]
    pub fn centre_m(&self) -> [f64; 2] {
        [
            0.5 * (self.x_min_m + self.x_max_m),
            0.5 * (self.y_min_m + self.y_max_m),
        ]
    }

    /// The rectangle grown by `margin_m` on every side.
    #[must_use]
    pub fn grown(&self, margin_m: f64) -> RectM {
        RectM {
            x_min_m: self.x_min_m - margin_m,
            x_max_m: self.x_max_m + margin_m,
            y_min_m: self.y_min_m - margin_m,
            y_max_m: self.y_max_m + margin_m,
        }
    }

    /// True when all four numbers are finite and max > min on both axes.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        [self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m]
            .iter()
            .all(|v| v.is_finite())
            && self.x_max_m > self.x_min_m
            && self.y_max_m > self.y_min_m
    }
}

/// A straight wall: a thick segment from `a_m` to `b_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub a_m: [f64; 2],
    pub b_m: [f64; 2],
    pub thickness_m: f64,
}

/// A static obstacle on the floor.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// A simple polygon (convex or not, not self-intersecting), vertices in order.
    Polygon { vertices_m: Vec<[f64; 2]> },
    /// A disc.
    Circle { centre_m: [f64; 2], radius_m: f64 },
    /// A thick segment.
    Segment {
        a_m: [f64; 2],
        b_m: [f64; 2],
        thickness_m: f64,
    },
}

/// A wireless charging pad, drawn as a square.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Charger {
    pub centre_m: [f64; 2],
    pub side_m: f64,
}

/// An image projected onto the floor (e.g. a coverage density), stretched over `world_rect`.
/// Row 0 of `rgba` is the top of the image, at `world_rect.y_max_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorImage {
    pub width_px: u32,
    pub height_px: u32,
    /// sRGB RGBA8, straight alpha, `width_px * height_px * 4` bytes, rows tightly packed.
    pub rgba: Vec<u8>,
    pub world_rect: RectM,
}

impl FloorImage {
    /// A PNG (any colour type; made straight-alpha sRGB RGBA8) stretched
    /// over `world_rect`.
    ///
    /// # Errors
    /// [`crate::RenderError::InvalidScene`] when the bytes are not a PNG.
    pub fn from_png(png: &[u8], world_rect: RectM) -> crate::error::Result<FloorImage> {
        let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
            .map_err(|e| crate::RenderError::InvalidScene {
                field: "floor_image".into(),
                reason: format!("not a PNG: {e}"),
            })?
            .to_rgba8();
        Ok(FloorImage {
            width_px: img.width(),
            height_px: img.height(),
            rgba: img.into_raw(),
            world_rect,
        })
    }
}

/// An ArUco marker lying on the floor (the arena's reference markers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorMarker {
    /// DICT_4X4_100 id (the Robotarium's reference markers are 47..=50).
    pub id: u32,
    pub centre_m: [f64; 2],
    /// Side of the marker's black square (6 cells), metres.
    pub side_m: f64,
    /// World angle of the direction from the marker's bottom edge to its top edge
    /// (the "up" of the marker image); pi/2 makes it upright in both views.
    pub up_rad: f64,
}

/// Everything that does not change during a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneStatic {
    /// The floor area (boundaries) of the arena.
    pub arena: RectM,
    pub walls: Vec<Wall>,
    pub obstacles: Vec<Obstacle>,
    pub chargers: Vec<Charger>,
    pub floor_image: Option<FloorImage>,
    pub reference_markers: Vec<FloorMarker>,
    /// Robot footprint diameter (GRITSBot X: 0.11 m; the 2016 GRITSBot: 0.08 m).
    pub robot_diameter_m: f64,
    /// Side of the ArUco marker on each robot (6 cells including the black border).
    pub marker_side_m: f64,
    /// Height of the robot's top (where its marker is) above the floor. 0 puts the markers
    /// in the floor plane, so one image-to-floor homography maps them exactly; a real
    /// height gives the real parallax in the camera view. The top view ignores it.
    pub robot_height_m: f64,
}

/// The reference markers of the Robotarium: ids 47..=50 at (-1,-1), (1,-1), (1,1), (-1,1) m.
#[must_use]
pub fn robotarium_reference_markers(side_m: f64) -> Vec<FloorMarker> {
    [
        (47, [-1.0, -1.0]),
        (48, [1.0, -1.0]),
        (49, [1.0, 1.0]),
        (50, [-1.0, 1.0]),
    ]
    .into_iter()
    .map(|(id, centre_m)| FloorMarker {
        id,
        centre_m,
        side_m,
        up_rad: std::f64::consts::FRAC_PI_2,
    })
    .collect()
}

/// Four walls of `thickness_m` just outside `arena`.
#[must_use]
pub fn boundary_walls(arena: &RectM, thickness_m: f64) -> Vec<Wall> {
    let h = 0.5 * thickness_m;
    let (x0, x1, y0, y1) = (
        arena.x_min_m - h,
        arena.x_max_m + h,
        arena.y_min_m - h,
        arena.y_max_m + h,
    );
    let wall = |a_m, b_m| Wall {
        a_m,
        b_m,
        thickness_m,
    };
    vec![
        wall([x0 - h, y0], [x1 + h, y0]),
        wall([x1, y0], [x1, y1]),
        wall([x1 + h, y1], [x0 - h, y1]),
        wall([x0, y1], [x0, y0]),
    ]
}

impl SceneStatic {
    /// The Robotarium: 3.2 x 2 m arena with 2 cm walls, reference markers 47-50, GRITSBot X
    /// robots (0.11 m) with 0.036 m markers in the floor plane, no obstacles or chargers.
    #[must_use]
    pub fn robotarium() -> SceneStatic {
        let arena = RectM::ROBOTARIUM;
        SceneStatic {
            arena,
            walls: boundary_walls(&arena, 0.02),
            obstacles: Vec::new(),
            chargers: Vec::new(),
            floor_image: None,
            reference_markers: robotarium_reference_markers(0.036),
            robot_diameter_m: 0.11,
            marker_side_m: 0.036,
            robot_height_m: 0.0,
        }
    }
}

impl Default for SceneStatic {
    fn default() -> Self {
        SceneStatic::robotarium()
    }
}

/// A planar pose in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    pub x_m: f64,
    pub y_m: f64,
    /// Heading: angle of the robot's forward axis from world +x, counter-clockwise.
    pub theta_rad: f64,
}

impl Pose2 {
    #[must_use]
    pub const fn new(x_m: f64, y_m: f64, theta_rad: f64) -> Pose2 {
        Pose2 {
            x_m,
            y_m,
            theta_rad,
        }
    }

    /// `world_from_robot * p_in_robot` (robot frame: x forward, y left).
    #[must_use]
    pub fn world_from_robot(&self, p_in_robot: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta_rad.sin_cos();
        [
            self.x_m + c * p_in_robot[0] - s * p_in_robot[1],
            self.y_m + s * p_in_robot[0] + c * p_in_robot[1],
        ]
    }

    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.x_m.is_finite() && self.y_m.is_finite() && self.theta_rad.is_finite()
    }
}

/// Whether a robot exists on the testbed or only in the twin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RobotKind {
    #[default]
    Physical,
    /// Simulated robot mixed into a run; drawn translucent with a dashed outline.
    Virtual,
}

/// One robot in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    pub id: u32,
    /// ArUco id of the marker on top (DICT_4X4_50 ids 0..50, DICT_4X4_100 up to 100);
    /// `None` draws no marker.
    pub marker_id: Option<u32>,
    pub pose: Pose2,
    pub color: Color,
    /// Left and right LED colours ([`Color::OFF`] when off).
    pub leds: [Color; 2],
    pub kind: RobotKind,
    /// Drawn as a circle around the robot centre when the safety overlay is on.
    pub safety_radius_m: f64,
    /// The safety filter changed this robot's command this step.
    pub barrier_active: bool,
    pub in_contact: bool,
    /// Contact points in the world frame (may be empty even when `in_contact`).
    pub contact_points_m: Vec<[f64; 2]>,
    /// Past positions, oldest first; the current pose is appended when drawn.
    pub trail_m: Vec<[f64; 2]>,
}

impl RobotState {
    /// A physical robot with marker id = `id`, palette colour, LEDs off, rps's 0.15 m
    /// safety radius, no contacts and no trail.
    #[must_use]
    pub fn new(id: u32, pose: Pose2) -> RobotState {
        RobotState {
            id,
            marker_id: Some(id),
            pose,
            color: Color::palette(id),
            leds: [Color::OFF; 2],
            kind: RobotKind::Physical,
            safety_radius_m: 0.15,
            barrier_active: false,
            in_contact: false,
            contact_points_m: Vec::new(),
            trail_m: Vec::new(),
        }
    }
}

/// The state of the run at one instant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameState {
    /// Time since the start of the run.
    pub time_s: f64,
    pub robots: Vec<RobotState>,
}
