//! Whether a robot touches anything now (another robot, a wall or an obstacle): its `colliding`
//! status. rapier's active contacts start within its prediction distance (2 cm here); each is
//! measured with the same test that counts a collision (within [`TOUCH`]).

use rapier2d::parry::query;
use rapier2d::prelude::*;

use super::geometry::touch;
use super::TOUCH;

/// Whether collider `h` touches another collider after the last step.
pub(in crate::world) fn touches_now(
    narrow_phase: &NarrowPhase,
    colliders: &ColliderSet,
    h: ColliderHandle,
) -> bool {
    narrow_phase
        .contact_pairs_with(h)
        .filter(|p| p.has_any_active_contact())
        .any(|p| {
            let (Some(c1), Some(c2)) = (colliders.get(p.collider1), colliders.get(p.collider2))
            else {
                return false;
            };
            let (pa, pb) = (c1.position(), c2.position());
            match (c1.shape().as_cuboid(), c2.shape().as_cuboid()) {
                (Some(a), Some(b)) => touch(a, pa, b, pb),
                // A round obstacle; a pair parry cannot measure keeps rapier's word.
                _ => query::distance(pa, c1.shape(), pb, c2.shape())
                    .map_or(true, |d| d.distance <= TOUCH),
            }
        })
}
