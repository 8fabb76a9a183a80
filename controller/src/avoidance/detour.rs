//! The way around a parked robot that stands between a robot and its goal.
//!
//! The task law drives straight at the goal, and ORCA only keeps the robot off what is in the
//! way: with a parked robot dead ahead the two cancel (a local minimum), and a stateless side
//! rule flips sides as the law steers back. A robot whose straight way to its goal is blocked
//! by a parked one prefers, instead of the law's velocity, the tangent past it on the side
//! nearer the way; a choice that stays the same while the robot goes around (moving along the
//! tangent keeps the parked robot on the same side of the new way), so no state is needed.

use super::lp::{det, V2};
use nalgebra::Rotation2;

/// The unit direction of the tangent from `p` past the disc of `radius` around `centre`, on
/// the side nearer the straight way from `p` to `goal` (right when the disc sits dead on it),
/// if the disc blocks that way: ahead of `p`, short of the goal, nearer the way than `radius`.
pub fn around(p: V2, goal: V2, centre: V2, radius: f64) -> Option<V2> {
    let way = goal - p;
    let length = way.norm();
    let to_centre = centre - p;
    let distance = to_centre.norm();
    if length < 1e-9 || distance <= radius {
        return None;
    }
    let along = to_centre.dot(&way) / length;
    let beside = det(way / length, to_centre);
    if along <= 0.0 || along >= length || beside.abs() >= radius {
        return None;
    }
    // The disc's centre left of the way (or on it): pass on its right.
    let side = if beside < 0.0 { 1.0 } else { -1.0 };
    let half_angle = (radius / distance).asin();
    Some(Rotation2::new(side * half_angle) * (to_centre / distance))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disc_dead_ahead_is_passed_on_the_right_and_one_aside_on_its_far_side() {
        let d = around(V2::zeros(), V2::new(4.0, 0.0), V2::new(2.0, 0.0), 1.0).unwrap();
        assert!(
            (d - V2::new(3f64.sqrt() / 2.0, -0.5)).norm() < 1e-12,
            "{d:?}"
        );
        let d = around(V2::zeros(), V2::new(4.0, 0.0), V2::new(2.0, -0.3), 1.0).unwrap();
        assert!(d.y > 0.0, "{d:?}");
    }

    #[test]
    fn a_disc_behind_beyond_or_beside_the_way_is_no_obstacle() {
        let goal = V2::new(4.0, 0.0);
        assert!(around(V2::zeros(), goal, V2::new(-2.0, 0.0), 1.0).is_none());
        assert!(around(V2::zeros(), goal, V2::new(6.0, 0.0), 1.0).is_none());
        assert!(around(V2::zeros(), goal, V2::new(2.0, 1.5), 1.0).is_none());
    }
}
