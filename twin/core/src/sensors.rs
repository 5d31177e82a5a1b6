//! What robots sense besides the overhead camera: their neighbours in the
//! communication graph (`[network]`) and their seven distance sensors
//! (`[sensors]`), both filled in the *sense* stage.
//!
//! # Distance sensors
//! The newer robot of the testbed (rps V2) carries seven ray sensors around
//! its front and sides. Sensor `k` sits at `DISTANCE_SENSOR_LAYOUT[k] =
//! [x_m, y_m, heading_rad]` in the robot's frame (`x` forward, `y` left,
//! origin at the robot's centre, the centre of its contact disc) and looks
//! along its heading:
//!
//! | k | position (m)    | heading          |
//! |---|-----------------|------------------|
//! | 0 | (-0.04, 0.04)   | pi (backwards)   |
//! | 1 | (0.00, 0.06)    | pi/2 (left)      |
//! | 2 | (0.04, 0.05)    | pi/4             |
//! | 3 | (0.05, 0.00)    | 0 (forward)      |
//! | 4 | (0.04, -0.05)   | -pi/4            |
//! | 5 | (0.00, -0.06)   | -pi/2 (right)    |
//! | 6 | (-0.04, -0.04)  | -pi (backwards)  |
//!
//! Each ray is cast with parry2d against the other robots (discs of the
//! model's diameter), the walls on the boundary (when `[arena] walls`) and
//! the obstacles, up to `range_m` (1.2 m). A hit at true distance `d` is
//! read as rps V2 reads it: lost with probability `dropout_prob` (0.035),
//! else replaced by a uniform draw in `[0, range]` with probability
//! `outlier_prob` (0.014), else `d (1 + error_frac z)` with `z ~ N(0, 1)`
//! and `error_frac = 0.03`, clipped to `[0, range]`. A lost reading and a
//! ray that hits nothing in range both read `NaN` (rps reports -1): a
//! comparison such as `d < 0.2` is then false. The draws come from the
//! run's [`Stream::Sensors`](crate::noise::Stream::Sensors).
//!
//! The cost is `7 N (N + walls + obstacle edges)` ray casts per step: fine
//! for tens of robots; the sensors are off unless a scene asks for them.

use parry2d::math::Vector;
use parry2d::query::{Ray, RayCast};
use parry2d::shape::{Ball, Segment};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::model::RobotModel;
use crate::noise::{Stream, gaussian, stream};
use crate::scene::{Network, Obstacle, Scene, SensorSettings};
use twin_control::graph::Laplacian;

/// Number of distance sensors per robot.
pub const DISTANCE_SENSORS: usize = 7;

/// rps V2's sensor layout: `[x_m, y_m, heading_rad]` of each sensor in the
/// robot's frame.
pub const DISTANCE_SENSOR_LAYOUT: [[f64; 3]; DISTANCE_SENSORS] = [
    [-0.04, 0.04, std::f64::consts::PI],
    [0.0, 0.06, std::f64::consts::FRAC_PI_2],
    [0.04, 0.05, std::f64::consts::FRAC_PI_4],
    [0.05, 0.0, 0.0],
    [0.04, -0.05, -std::f64::consts::FRAC_PI_4],
    [0.0, -0.06, -std::f64::consts::FRAC_PI_2],
    [-0.04, -0.04, -std::f64::consts::PI],
];

/// A static thing a ray can hit.
#[derive(Debug, Clone)]
enum Static {
    Segment(Segment),
    Ball { centre: Vector, ball: Ball },
}

/// The distance sensors of every robot of a run.
#[derive(Debug, Clone)]
pub struct DistanceSensors {
    settings: SensorSettings,
    robot: Ball,
    statics: Vec<Static>,
    rng: ChaCha8Rng,
}

fn vec2(p: [f64; 2]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32)
}

impl DistanceSensors {
    /// The sensors of `scene`'s robots (of `model`'s size), drawing from the
    /// sensor stream of `seed`.
    #[must_use]
    pub fn new(scene: &Scene, model: &RobotModel, seed: u64) -> Self {
        let mut statics = Vec::new();
        if scene.arena.walls {
            let [x0, x1, y0, y1] = scene.arena.boundary;
            let c = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
            for k in 0..4 {
                statics.push(Static::Segment(Segment::new(
                    vec2(c[k]),
                    vec2(c[(k + 1) % 4]),
                )));
            }
        }
        for o in &scene.obstacles {
            match o {
                Obstacle::Point { p, radius_m } => statics.push(Static::Ball {
                    centre: vec2(*p),
                    ball: Ball::new(*radius_m as f32),
                }),
                _ => statics.extend(
                    o.edges()
                        .into_iter()
                        .map(|[a, b]| Static::Segment(Segment::new(vec2(a), vec2(b)))),
                ),
            }
        }
        Self {
            settings: scene.sensors.clone(),
            robot: Ball::new(model.radius_m() as f32),
            statics,
            rng: stream(seed, Stream::Sensors),
        }
    }

    /// The true distance (m) along sensor `k` of robot `i` to the nearest
    /// thing, `None` if nothing is within range. `poses` are the robots'
    /// true poses.
    #[must_use]
    pub fn true_distance_m(&self, poses: &[[f64; 3]], i: usize, k: usize) -> Option<f64> {
        let p = poses[i];
        let [sx, sy, sh] = DISTANCE_SENSOR_LAYOUT[k];
        let (s, c) = p[2].sin_cos();
        let origin = [p[0] + c * sx - s * sy, p[1] + s * sx + c * sy];
        let (ds, dc) = (p[2] + sh).sin_cos();
        let dir = Vector::new(dc as f32, ds as f32);
        let range = self.settings.range_m as f32;
        let mut best: Option<f32> = None;
        let mut hit = |t: Option<f32>| {
            if let Some(t) = t
                && best.is_none_or(|b| t < b)
            {
                best = Some(t);
            }
        };
        let o = vec2(origin);
        for shape in &self.statics {
            match shape {
                Static::Segment(seg) => hit(seg.cast_local_ray(&Ray::new(o, dir), range, true)),
                Static::Ball { centre, ball } => {
                    hit(ball.cast_local_ray(&Ray::new(o - *centre, dir), range, true));
                }
            }
        }
        let reach2 = (self.settings.range_m + self.robot.radius as f64).powi(2);
        for (j, q) in poses.iter().enumerate() {
            if j == i || (q[0] - origin[0]).powi(2) + (q[1] - origin[1]).powi(2) > reach2 {
                continue;
            }
            let ray = Ray::new(o - vec2([q[0], q[1]]), dir);
            hit(self.robot.cast_local_ray(&ray, range, true));
        }
        best.map(f64::from)
    }

    /// Reads every sensor of every robot at its true pose into `out` (one
    /// row per robot, `NaN` for no reading).
    pub fn read(&mut self, poses: &[[f64; 3]], out: &mut Vec<[f64; DISTANCE_SENSORS]>) {
        out.clear();
        let s = self.settings.clone();
        for i in 0..poses.len() {
            let mut row = [f64::NAN; DISTANCE_SENSORS];
            for (k, reading) in row.iter_mut().enumerate() {
                let Some(d) = self.true_distance_m(poses, i, k) else {
                    continue;
                };
                // Three draws per hit, always, so a setting of 0 leaves the
                // later draws unchanged.
                let (u_drop, u_out): (f64, f64) = (self.rng.random(), self.rng.random());
                let z = gaussian(&mut self.rng, 1.0);
                *reading = if u_drop < s.dropout_prob {
                    f64::NAN
                } else if u_out < s.outlier_prob {
                    self.rng.random::<f64>() * s.range_m
                } else {
                    (d + s.error_frac * d * z).clamp(0.0, s.range_m)
                };
            }
            out.push(row);
        }
    }
}

/// The neighbour sets of a run's communication graph.
#[derive(Debug, Clone)]
pub struct Neighbourhoods {
    /// `Some` for a delta-disk graph: recomputed every step.
    radius_m: Option<f64>,
    sets: Vec<Vec<usize>>,
    order: Vec<usize>,
}

impl Neighbourhoods {
    /// The graph `network` on `n` robots.
    #[must_use]
    pub fn new(network: &Network, n: usize) -> Self {
        let laplacian = match network {
            Network::None | Network::DeltaDisk { .. } => Laplacian::empty(n),
            Network::Complete => Laplacian::complete(n),
            // Sizes were checked when the scene was read; a scene built by
            // hand with too few robots gets no edges rather than a panic.
            Network::Cycle => Laplacian::cycle(n).unwrap_or_else(|_| Laplacian::empty(n)),
            Network::Line => Laplacian::line(n).unwrap_or_else(|_| Laplacian::empty(n)),
            Network::Random { extra_edges, seed } => {
                let mut rng = stream(*seed, Stream::Controller);
                Laplacian::random_connected(n, *extra_edges, &mut rng)
            }
            Network::Edges { edges } => {
                Laplacian::from_edges(n, edges).unwrap_or_else(|_| Laplacian::empty(n))
            }
        };
        Self {
            radius_m: match network {
                Network::DeltaDisk { radius_m } => Some(*radius_m),
                _ => None,
            },
            sets: (0..n).map(|i| laplacian.neighbours(i)).collect(),
            order: (0..n).collect(),
        }
    }

    /// Updates a delta-disk graph from the robots' observed poses (a sweep
    /// along x over the robots kept sorted between steps).
    pub fn update(&mut self, observed_poses: &[[f64; 3]]) {
        let Some(radius) = self.radius_m else {
            return;
        };
        let p = observed_poses;
        self.order
            .sort_by(|&a, &b| p[a][0].total_cmp(&p[b][0]).then(a.cmp(&b)));
        self.sets.iter_mut().for_each(Vec::clear);
        for (k, &i) in self.order.iter().enumerate() {
            for &j in &self.order[k + 1..] {
                if p[j][0] - p[i][0] > radius {
                    break;
                }
                if (p[j][0] - p[i][0]).hypot(p[j][1] - p[i][1]) <= radius {
                    self.sets[i].push(j);
                    self.sets[j].push(i);
                }
            }
        }
        self.sets.iter_mut().for_each(|s| s.sort_unstable());
    }

    /// Each robot's neighbours (indices in scene order, sorted).
    #[must_use]
    pub fn sets(&self) -> &[Vec<usize>] {
        &self.sets
    }
}

/// Everything the sense stage fills in besides the poses.
#[derive(Debug, Clone)]
pub struct Senses {
    neighbourhoods: Neighbourhoods,
    sensors: Option<DistanceSensors>,
    distances_m: Vec<[f64; DISTANCE_SENSORS]>,
}

impl Senses {
    /// The senses of a run of `scene` with `model` and `seed`.
    #[must_use]
    pub fn new(scene: &Scene, model: &RobotModel, seed: u64) -> Self {
        Self {
            neighbourhoods: Neighbourhoods::new(&scene.network, scene.robots.len()),
            sensors: scene
                .sensors
                .enabled
                .then(|| DistanceSensors::new(scene, model, seed)),
            distances_m: Vec::new(),
        }
    }

    /// One sense stage: neighbours from the observed poses, sensor readings
    /// from the true ones.
    pub fn update(&mut self, true_poses: &[[f64; 3]], observed_poses: &[[f64; 3]]) {
        self.neighbourhoods.update(observed_poses);
        if let Some(s) = &mut self.sensors {
            s.read(true_poses, &mut self.distances_m);
        }
    }

    /// Each robot's neighbours (indices in scene order, sorted).
    #[must_use]
    pub fn neighbours(&self) -> &[Vec<usize>] {
        self.neighbourhoods.sets()
    }

    /// Each robot's distance readings (m, `NaN` for none); empty when the
    /// sensors are off.
    #[must_use]
    pub fn distances_m(&self) -> &[[f64; DISTANCE_SENSORS]] {
        &self.distances_m
    }
}
