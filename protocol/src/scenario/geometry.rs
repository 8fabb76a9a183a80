//! Shapes of the scenario for the geometric checks (parry2d, no physics world needed).

use parry2d::math::{Pose as ParryPose, Vec2};
use parry2d::query::intersection_test;
use parry2d::shape::{Ball, Cuboid, Shape};

use super::{Obstacle, Pose, RobotParams};

/// A placed shape.
pub struct Placed {
    pose: ParryPose,
    shape: Box<dyn Shape>,
}

impl Placed {
    pub fn intersects(&self, other: &Placed) -> bool {
        // Cuboids and balls are always supported; treat "unsupported" as overlapping.
        intersection_test(&self.pose, &*self.shape, &other.pose, &*other.shape)
            .map_or(true, |hit| hit.intersecting)
    }
}

/// A robot's chassis at a pose.
pub fn robot(params: &RobotParams, pose: Pose) -> Placed {
    Placed {
        pose: ParryPose::new(Vec2::new(pose.x as f32, pose.y as f32), pose.theta as f32),
        shape: Box::new(Cuboid::new(Vec2::new(
            (params.footprint[0] / 2.0) as f32,
            (params.footprint[1] / 2.0) as f32,
        ))),
    }
}

pub fn obstacle(obstacle: &Obstacle) -> Placed {
    match *obstacle {
        Obstacle::Box {
            center,
            size,
            angle,
        } => Placed {
            pose: ParryPose::new(Vec2::new(center[0] as f32, center[1] as f32), angle as f32),
            shape: Box::new(Cuboid::new(Vec2::new(
                (size[0] / 2.0) as f32,
                (size[1] / 2.0) as f32,
            ))),
        },
        Obstacle::Circle { center, radius } => Placed {
            pose: ParryPose::new(Vec2::new(center[0] as f32, center[1] as f32), 0.0),
            shape: Box::new(Ball::new(radius as f32)),
        },
    }
}

/// A disc, for the conservative placement of generated robots.
pub fn disc(x: f64, y: f64, radius: f64) -> Placed {
    Placed {
        pose: ParryPose::new(Vec2::new(x as f32, y as f32), 0.0),
        shape: Box::new(Ball::new(radius as f32)),
    }
}

/// True when the chassis at `pose` lies wholly inside the arena (walls at ±size/2).
pub fn inside_arena(params: &RobotParams, pose: Pose, size: [f64; 2]) -> bool {
    let (hl, hw) = (params.footprint[0] / 2.0, params.footprint[1] / 2.0);
    let (c, s) = (pose.theta.cos().abs(), pose.theta.sin().abs());
    let ex = hl * c + hw * s;
    let ey = hl * s + hw * c;
    pose.x.abs() + ex <= size[0] / 2.0 && pose.y.abs() + ey <= size[1] / 2.0
}
