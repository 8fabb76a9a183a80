//! A reference must keep the robot inside the arena and off the obstacles: there is no
//! collision avoidance, so a reference through a wall is a scenario error, not something to
//! discover by crashing.

use super::Reference;
use crate::scenario::{geometry, RobotSpec, World};

/// Checks `reference` with a disc of the chassis's half width around each of its points; the
/// error says where it leaves the arena or which obstacle it runs into.
pub fn check(reference: &Reference, spec: &RobotSpec, world: &World) -> Result<(), String> {
    let radius = 0.5 * spec.params.footprint[1];
    let half = [world.size[0] / 2.0 - radius, world.size[1] / 2.0 - radius];
    let obstacles: Vec<_> = world.obstacles.iter().map(geometry::obstacle).collect();
    for p in reference.samples() {
        if p.x.abs() > half[0] || p.y.abs() > half[1] {
            return Err(format!(
                "the {} leaves the arena at ({:.2}, {:.2}), t = {:.2} s: move its waypoints or goal inward",
                spec.task.kind(), p.x, p.y, p.t
            ));
        }
        let disc = geometry::disc(p.x, p.y, radius);
        if let Some(i) = obstacles.iter().position(|o| disc.intersects(o)) {
            return Err(format!(
                "the {} runs into world.obstacles[{i}] at ({:.2}, {:.2}), t = {:.2} s",
                spec.task.kind(),
                p.x,
                p.y,
                p.t
            ));
        }
    }
    Ok(())
}
