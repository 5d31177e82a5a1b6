//! The contact world: robots as rigid discs in a rapier2d world seen from
//! above (no gravity), walls and obstacles as static colliders.
//!
//! Robots are dynamic bodies of the model's mass and diameter. Each step
//! their motors drive them towards the commanded velocity with a bounded
//! force (at most `m * max_accel_mps2`, and a bounded torque likewise),
//! applied as an impulse before the physics step; contacts are then
//! resolved by rapier's solver, so collisions produce real impulses that
//! change the robots' velocities, and nothing passes through anything.

use rapier2d::prelude::*;
use serde::Serialize;

use crate::model::RobotModel;
use crate::scene::{Obstacle, Scene};

/// Thickness of the boundary walls (m).
const WALL_THICKNESS_M: f32 = 0.1;

/// `user_data` tag of a wall collider (robots carry their index).
const TAG_WALL: u128 = 1 << 64;
/// `user_data` tag base of obstacle colliders (plus the obstacle index).
const TAG_OBSTACLE: u128 = 2 << 64;

/// What a robot touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "index")]
pub enum Body {
    /// Robot number `i` (scene order).
    Robot(usize),
    /// A boundary wall.
    Wall,
    /// Obstacle number `k` (scene order).
    Obstacle(usize),
}

impl Body {
    fn from_tag(tag: u128) -> Self {
        if tag >= TAG_OBSTACLE {
            Body::Obstacle((tag - TAG_OBSTACLE) as usize)
        } else if tag >= TAG_WALL {
            Body::Wall
        } else {
            Body::Robot(tag as usize)
        }
    }
}

/// One contact of the last step: two bodies touching with a positive
/// normal impulse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Contact {
    pub a: Body,
    pub b: Body,
    /// Deepest contact point (world, m).
    pub point_m: [f64; 2],
    /// Contact normal from `a` to `b` (world, unit).
    pub normal: [f64; 2],
    /// Total normal impulse of the pair during the step (N s).
    pub impulse_ns: f64,
}

/// The rapier world of one run.
pub struct ContactWorld {
    world: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    max_dv_mps: f64,
    max_dw_radps: f64,
    contacts: Vec<Contact>,
    in_contact: Vec<bool>,
}

fn v2(p: [f64; 2]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32)
}

impl ContactWorld {
    /// Builds the world of `scene` with the robots at `poses`.
    #[must_use]
    pub fn new(scene: &Scene, model: &RobotModel, poses: &[[f64; 3]]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = scene.dt_s as f32;
        // Speculative contacts must catch two robots closing at full speed
        // within one step (2 x 0.2 m/s / 30 Hz = 13 mm): rapier's default
        // 20 mm prediction distance does, so tolerances stay at 1 m units.
        // Contact recycling skips a pair's narrow-phase update while its
        // relative pose drifts less than the prediction distance, which
        // lets two robots closing at full speed step into each other before
        // their first contact is seen (2.8 mm deep at 0.13 m/s each): off.
        world.integration_parameters.contact_recycling = false;

        let fixed = world.insert_body(RigidBodyBuilder::fixed());
        if scene.arena.walls {
            let [x0, x1, y0, y1] = scene.arena.boundary.map(|v| v as f32);
            let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            let (hw, hh, t) = (0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * WALL_THICKNESS_M);
            for (x, y, hx, hy) in [
                (cx, y1 + t, hw + 2.0 * t, t),
                (cx, y0 - t, hw + 2.0 * t, t),
                (x1 + t, cy, t, hh + 2.0 * t),
                (x0 - t, cy, t, hh + 2.0 * t),
            ] {
                world.insert_collider(
                    ColliderBuilder::cuboid(hx, hy)
                        .translation(Vector::new(x, y))
                        .friction(model.friction as f32)
                        .restitution(model.restitution as f32)
                        .user_data(TAG_WALL),
                    Some(fixed),
                );
            }
        }
        for (k, o) in scene.obstacles.iter().enumerate() {
            let builder = match o {
                Obstacle::Segment { a, b } => ColliderBuilder::segment(v2(*a), v2(*b)),
                Obstacle::Polygon { points } => {
                    let mut vs: Vec<Vector> = points.iter().map(|p| v2(*p)).collect();
                    vs.push(vs[0]);
                    ColliderBuilder::polyline(vs, None)
                }
                Obstacle::Point { p, radius_m } => {
                    ColliderBuilder::ball(*radius_m as f32).translation(v2(*p))
                }
            };
            world.insert_collider(
                builder
                    .friction(model.friction as f32)
                    .restitution(model.restitution as f32)
                    .user_data(TAG_OBSTACLE + k as u128),
                Some(fixed),
            );
        }

        let bodies = poses
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                let (body, _) = world.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(Vector::new(pose[0] as f32, pose[1] as f32))
                        .rotation(pose[2] as f32)
                        .can_sleep(false)
                        .user_data(i as u128),
                    ColliderBuilder::ball(model.radius_m() as f32)
                        // Physical robots are kinematic: see their contacts
                        // with walls and each other too.
                        .active_collision_types(ActiveCollisionTypes::all())
                        .mass(model.mass_kg as f32)
                        .friction(model.friction as f32)
                        .restitution(model.restitution as f32)
                        .user_data(i as u128),
                );
                body
            })
            .collect::<Vec<_>>();

        Self {
            world,
            max_dv_mps: model.max_accel_mps2 * scene.dt_s,
            max_dw_radps: model.max_angular_accel_radps2 * scene.dt_s,
            contacts: Vec::new(),
            in_contact: vec![false; bodies.len()],
            bodies,
        }
    }

    /// Number of robots.
    #[must_use]
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// Whether the world has no robots.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Pose `[x_m, y_m, theta_rad]` of robot `i`, theta in (-pi, pi].
    #[must_use]
    pub fn pose(&self, i: usize) -> [f64; 3] {
        let b = &self.world.bodies[self.bodies[i]];
        let t = b.translation();
        [t.x as f64, t.y as f64, b.rotation().angle() as f64]
    }

    /// World velocity `[vx_mps, vy_mps, omega_radps]` of robot `i`.
    #[must_use]
    pub fn velocity(&self, i: usize) -> [f64; 3] {
        let b = &self.world.bodies[self.bodies[i]];
        let v = b.linvel();
        [v.x as f64, v.y as f64, b.angvel() as f64]
    }

    /// Makes robot `i` a kinematic body: it no longer obeys its motors but
    /// follows the poses given to [`follow`](Self::follow) (a physical robot
    /// seen by its tracker). Contacts push the others, never it.
    pub fn make_kinematic(&mut self, i: usize) {
        let b = &mut self.world.bodies[self.bodies[i]];
        b.set_body_type(RigidBodyType::KinematicPositionBased, true);
    }

    /// Whether robot `i` is kinematic.
    #[must_use]
    pub fn is_kinematic(&self, i: usize) -> bool {
        self.world.bodies[self.bodies[i]].is_kinematic()
    }

    /// Kinematic robot `i` moves to `pose` (`[x_m, y_m, theta_rad]`) during
    /// the next step, with the velocity that takes it there.
    pub fn follow(&mut self, i: usize, pose: [f64; 3]) {
        let b = &mut self.world.bodies[self.bodies[i]];
        b.set_next_kinematic_position(body_pose(pose));
    }

    /// Puts kinematic robot `i` at `pose` now, at rest: where a physical robot
    /// is first seen, however far from its scene pose (not a move).
    pub fn place(&mut self, i: usize, pose: [f64; 3]) {
        let b = &mut self.world.bodies[self.bodies[i]];
        b.set_position(body_pose(pose), true);
        b.set_linvel(Vector::ZERO, true);
        b.set_angvel(0.0, true);
    }

    /// The motors: moves each robot's velocity towards `targets[i]`
    /// (`[vx_mps, vy_mps, omega_radps]`, world frame) by at most the change
    /// the bounded drive force (and torque) can make in one step. Kinematic
    /// robots are left alone.
    pub fn drive(&mut self, targets: &[[f64; 3]]) {
        for (h, t) in self.bodies.iter().zip(targets) {
            let b = &mut self.world.bodies[*h];
            if b.is_kinematic() {
                continue;
            }
            let v = b.linvel();
            let (dx, dy) = (t[0] - v.x as f64, t[1] - v.y as f64);
            let dv = dx.hypot(dy);
            let k = if dv > self.max_dv_mps {
                self.max_dv_mps / dv
            } else {
                1.0
            };
            let w = b.angvel() as f64;
            let dw = (t[2] - w).clamp(-self.max_dw_radps, self.max_dw_radps);
            b.set_linvel(
                Vector::new((v.x as f64 + k * dx) as f32, (v.y as f64 + k * dy) as f32),
                true,
            );
            b.set_angvel((w + dw) as f32, true);
        }
    }

    /// Advances the world by one time step and collects its contacts.
    pub fn step(&mut self) {
        self.world.step();
        self.collect_contacts();
    }

    fn collect_contacts(&mut self) {
        self.contacts.clear();
        self.in_contact.iter_mut().for_each(|c| *c = false);
        for pair in self.world.narrow_phase.contact_pairs() {
            let impulse = pair.total_impulse_magnitude();
            let c1 = &self.world.colliders[pair.collider1];
            let c2 = &self.world.colliders[pair.collider2];
            // Between two non-dynamic bodies (a tracked physical robot and a
            // wall, say) the solver applies no impulse: they are in contact
            // when their shapes touch.
            let dynamic = |c: &Collider| {
                c.parent()
                    .is_some_and(|h| self.world.bodies[h].is_dynamic())
            };
            let touching = || {
                pair.manifolds()
                    .iter()
                    .flat_map(|m| &m.points)
                    .any(|p| p.dist <= 0.0)
            };
            let reported = impulse > 0.0 || (!dynamic(c1) && !dynamic(c2) && touching());
            if !reported {
                continue;
            }
            let (a, b) = (Body::from_tag(c1.user_data), Body::from_tag(c2.user_data));
            let mut deepest: Option<(f32, Vector, Vector)> = None;
            for m in pair.manifolds() {
                for p in &m.points {
                    if deepest.is_none_or(|d| p.dist < d.0) {
                        deepest = Some((p.dist, c1.position() * p.local_p1, m.data.normal));
                    }
                }
            }
            let (point, normal) = deepest.map_or((Vector::ZERO, Vector::ZERO), |d| (d.1, d.2));
            for body in [a, b] {
                if let Body::Robot(i) = body {
                    self.in_contact[i] = true;
                }
            }
            self.contacts.push(Contact {
                a,
                b,
                point_m: [point.x as f64, point.y as f64],
                normal: [normal.x as f64, normal.y as f64],
                impulse_ns: impulse as f64,
            });
        }
        // The narrow phase iterates in its own order; report a stable one.
        self.contacts.sort_by_key(|c| (key(c.a), key(c.b)));
    }

    /// The contacts of the last step, sorted by body.
    #[must_use]
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// Whether robot `i` touched anything during the last step.
    #[must_use]
    pub fn in_contact(&self, i: usize) -> bool {
        self.in_contact[i]
    }
}

/// A body's pose in rapier's single precision, from `[x_m, y_m, theta_rad]`.
fn body_pose(pose: [f64; 3]) -> Pose {
    Pose::new(Vector::new(pose[0] as f32, pose[1] as f32), pose[2] as f32)
}

fn key(b: Body) -> (u8, usize) {
    match b {
        Body::Robot(i) => (0, i),
        Body::Wall => (1, 0),
        Body::Obstacle(k) => (2, k),
    }
}
