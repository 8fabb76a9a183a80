//! The rapier2d world of a fleet: walls, obstacles, and one dynamic body per robot driven by
//! its wheels' forces. Nothing here knows about IPC.

use fleet_protocol::scenario::{Obstacle, ResolvedScenario};
use fleet_protocol::wire::{RobotState, RobotStatus};
use rapier2d::prelude::*;

use crate::noise::params::Physical;
use crate::wheel::{self, BodyMotion, Drive};

mod contacts;
pub use contacts::Contacts;

/// Thickness of the arena's walls, outside the arena.
const WALL_THICKNESS: f32 = 0.5;
/// Friction between chassis, walls and obstacles when they touch (not the ground's).
const CHASSIS_FRICTION: f32 = 0.3;
/// A robot commanded to move that stays slower than this (m/s, rad/s) for
/// [`STALL_STEPS`] physics steps counts as stalled.
const STALL_SPEED: f32 = 0.01;
const STALL_STEPS: u32 = 100;

/// One robot's body, drive and wheel state.
struct Robot {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    /// The drive as the robot really is (`[noise]`'s spread of its parameters applied).
    drive: Drive,
    /// The wheel radius the controller knows (the scenario's): commands become wheel speeds
    /// with it, whatever the real one.
    nominal_radius: f32,
    spin: [f32; 2],
    setpoint: [f32; 2],
    /// `[noise]`'s actuation noise on the set-points this control tick (rad/s).
    wheel_noise: [f32; 2],
    command: [f32; 2],
    still_steps: u32,
}

pub struct FleetWorld {
    world: PhysicsWorld,
    robots: Vec<Robot>,
    dt: f32,
    contacts: Contacts,
    /// Whether `[noise]` adds actuation noise (else the set-points are used untouched).
    actuation_noise: bool,
}

impl FleetWorld {
    pub fn new(s: &ResolvedScenario) -> Self {
        let dt = s.timing.physics_dt() as f32;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = dt;
        crate::physics_threads::configure(&mut world, crate::physics_threads::workers(&s.timing));
        if !continuous_collision_needed(s) {
            world.integration_parameters.max_ccd_substeps = 0;
        }
        add_walls(&mut world, s.world.size);
        for o in &s.world.obstacles {
            world.colliders.insert(obstacle_collider(o));
        }
        let spread = s.noise.as_ref().filter(|n| n.spreads());
        let robots = s
            .robots
            .iter()
            .enumerate()
            .map(|(index, spec)| {
                let p = &spec.params;
                let real = match spread {
                    Some(noise) => Physical::spread(noise, s.seed, index, p, s.world.friction),
                    None => Physical::nominal(p, s.world.friction),
                };
                let body = world.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(Vector::new(spec.start.x as f32, spec.start.y as f32))
                        .rotation(spec.start.theta as f32),
                );
                let collider = ColliderBuilder::cuboid(
                    (p.footprint[0] / 2.0) as f32,
                    (p.footprint[1] / 2.0) as f32,
                )
                .mass(real.mass as f32)
                .friction(CHASSIS_FRICTION)
                .restitution(0.0)
                .user_data(contacts::robot_tag(index))
                .active_events(ActiveEvents::COLLISION_EVENTS);
                let collider =
                    world
                        .colliders
                        .insert_with_parent(collider, body, &mut world.bodies);
                Robot {
                    body,
                    collider,
                    drive: Drive::new(
                        real.mass as f32,
                        [p.footprint[0] as f32, p.footprint[1] as f32],
                        real.wheel_radius as f32,
                        p.wheel_separation as f32,
                        real.max_wheel_torque as f32,
                        real.grip as f32,
                    ),
                    nominal_radius: p.wheel_radius as f32,
                    spin: [0.0; 2],
                    setpoint: [0.0; 2],
                    wheel_noise: [0.0; 2],
                    command: [0.0; 2],
                    still_steps: 0,
                }
            })
            .collect();
        let contacts = Contacts::new(
            s.robots
                .iter()
                .map(|r| [r.params.footprint[0] as f32, r.params.footprint[1] as f32]),
        );
        Self {
            world,
            robots,
            dt,
            contacts,
            actuation_noise: s.noise.is_some_and(|n| n.wheel_speed_sd > 0.0),
        }
    }

    /// Sets robot `i`'s commanded (V, ω): the wheels' motors chase the matching set-points,
    /// made with the nominal wheel radius (the controller's).
    pub fn set_command(&mut self, i: usize, v: f64, omega: f64) {
        let r = &mut self.robots[i];
        r.command = [v as f32, omega as f32];
        let known = Drive {
            wheel_radius: r.nominal_radius,
            ..r.drive
        };
        r.setpoint = known.wheel_setpoints(v as f32, omega as f32);
    }

    /// `[noise]`'s actuation noise for this control tick: `offsets(i)` for every robot whose
    /// command is not exactly (0, 0), none for a robot held standing.
    pub fn set_wheel_noise(&mut self, mut offsets: impl FnMut(usize) -> [f32; 2]) {
        for (i, r) in self.robots.iter_mut().enumerate() {
            r.wheel_noise = if r.command == [0.0; 2] {
                [0.0; 2]
            } else {
                offsets(i)
            };
        }
    }

    /// One physics step: every robot's wheel forces, then rapier.
    pub fn step(&mut self) {
        let dt = self.dt;
        let noisy = self.actuation_noise;
        for r in &mut self.robots {
            let body = &mut self.world.bodies[r.body];
            body.reset_forces(false);
            body.reset_torques(false);
            let rot = *body.rotation();
            let (forward_axis, left_axis) = (
                Vector::new(rot.cos(), rot.sin()),
                Vector::new(-rot.sin(), rot.cos()),
            );
            let linvel = body.linvel();
            let motion = BodyMotion {
                forward: linvel.dot(forward_axis),
                lateral: linvel.dot(left_axis),
                yaw_rate: body.angvel(),
            };
            let setpoint = if noisy {
                [
                    r.setpoint[0] + r.wheel_noise[0],
                    r.setpoint[1] + r.wheel_noise[1],
                ]
            } else {
                r.setpoint
            };
            let f = wheel::solve(&r.drive, motion, r.spin, setpoint, dt);
            r.spin = f.spin;
            let centre = body.translation();
            let half_b = 0.5 * r.drive.wheel_separation;
            for (i, side) in [1.0f32, -1.0].into_iter().enumerate() {
                let patch = centre + left_axis * (side * half_b);
                let force = forward_axis * f.longitudinal[i] + left_axis * f.lateral[i];
                body.add_force_at_point(force, patch, true);
            }
            let moving = motion.forward.abs() > STALL_SPEED || motion.yaw_rate.abs() > STALL_SPEED;
            let asked =
                r.command[0].abs() > 5.0 * STALL_SPEED || r.command[1].abs() > 5.0 * STALL_SPEED;
            r.still_steps = if asked && !moving {
                r.still_steps + 1
            } else {
                0
            };
        }
        self.world.step_with_events(&(), &self.contacts.collector);
        self.contacts.take_events(&self.world.colliders);
    }

    /// Writes every robot's measured state into `out` (len = robot count). `watchdog[i]` marks
    /// robots the sim has stopped for want of commands.
    pub fn read_states(&self, out: &mut [RobotState], watchdog: &[bool]) {
        for (i, (r, s)) in self.robots.iter().zip(out.iter_mut()).enumerate() {
            let body = &self.world.bodies[r.body];
            let t = body.translation();
            let rot = body.rotation();
            let v = body.linvel().dot(Vector::new(rot.cos(), rot.sin()));
            let status = if watchdog[i] {
                RobotStatus::WatchdogStopped
            } else if r.still_steps >= STALL_STEPS {
                RobotStatus::Stalled
            } else if self.touching(r.collider) {
                RobotStatus::Colliding
            } else {
                RobotStatus::Ok
            };
            *s = RobotState {
                x: t.x as f64,
                y: t.y as f64,
                theta: rot.angle() as f64,
                v: v as f64,
                omega: body.angvel() as f64,
                wheel_left: r.spin[0] as f64,
                wheel_right: r.spin[1] as f64,
                status: status as u32,
                // The referee's verdict and the task's reference are filled in by the run loop.
                task_done: 0,
                ..*s
            };
        }
    }

    /// Lowers each robot's smallest clearance to another robot by the distances now
    /// ([`FleetWorld::contacts`]); the run loop samples once per control tick.
    pub fn sample_clearances(&mut self) {
        self.contacts.poses.clear();
        let bodies = &self.world.bodies;
        (self.contacts.poses).extend(self.robots.iter().map(|r| *bodies[r.body].position()));
        self.contacts.sample_clearance();
    }

    /// Robot–robot contact starts and clearances so far.
    pub fn contacts(&self) -> &Contacts {
        &self.contacts
    }

    /// Whether the robot's collider touches anything (a robot, a wall, an obstacle) now.
    fn touching(&self, collider: ColliderHandle) -> bool {
        contacts::touches_now(&self.world.narrow_phase, &self.world.colliders, collider)
    }
}

/// Whether rapier's automatic continuous collision detection (fast bodies against walls and
/// obstacles) can matter: only if a robot's footprint at its top speed (v-max, plus omega-max
/// times its circumscribed radius for the corners of a turning robot) moves more than a tenth of
/// the thinnest robot, obstacle or wall in one physics step. Otherwise nothing can tunnel, and CCD
/// off saves 3–5% of a step with trajectories unchanged (BENCHMARKS.md, "Physics in contact").
fn continuous_collision_needed(s: &ResolvedScenario) -> bool {
    let fastest = s
        .robots
        .iter()
        .map(|r| r.params.v_max + r.params.omega_max * r.params.bounding_radius())
        .fold(0.0, f64::max);
    let robots = s
        .robots
        .iter()
        .map(|r| r.params.footprint[0].min(r.params.footprint[1]) / 2.0);
    let obstacles = s.world.obstacles.iter().map(|o| match *o {
        Obstacle::Box { size, .. } => size[0].min(size[1]) / 2.0,
        Obstacle::Circle { radius, .. } => radius,
    });
    let thinnest = robots
        .chain(obstacles)
        .fold(f64::from(WALL_THICKNESS) / 2.0, f64::min);
    fastest * s.timing.physics_dt() > 0.1 * thinnest
}

fn add_walls(world: &mut PhysicsWorld, size: [f64; 2]) {
    let (hw, hh) = (size[0] as f32 / 2.0, size[1] as f32 / 2.0);
    let t = WALL_THICKNESS / 2.0;
    let walls = [
        (Vector::new(0.0, hh + t), Vector::new(hw + 2.0 * t, t)),
        (Vector::new(0.0, -hh - t), Vector::new(hw + 2.0 * t, t)),
        (Vector::new(hw + t, 0.0), Vector::new(t, hh + 2.0 * t)),
        (Vector::new(-hw - t, 0.0), Vector::new(t, hh + 2.0 * t)),
    ];
    for (centre, half) in walls {
        world.colliders.insert(
            ColliderBuilder::cuboid(half.x, half.y)
                .translation(centre)
                .friction(CHASSIS_FRICTION),
        );
    }
}

fn obstacle_collider(o: &Obstacle) -> ColliderBuilder {
    match *o {
        Obstacle::Box {
            center,
            size,
            angle,
        } => ColliderBuilder::cuboid(size[0] as f32 / 2.0, size[1] as f32 / 2.0)
            .translation(Vector::new(center[0] as f32, center[1] as f32))
            .rotation(angle as f32),
        Obstacle::Circle { center, radius } => ColliderBuilder::ball(radius as f32)
            .translation(Vector::new(center[0] as f32, center[1] as f32)),
    }
    .friction(CHASSIS_FRICTION)
}

#[cfg(test)]
mod tests;
