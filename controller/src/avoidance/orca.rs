//! The half-planes of ORCA: for a neighbour, the velocities that keep clear of it for a time
//! horizon (its share of the avoidance: half for a moving robot, all of it for one that
//! stands still); for a wall or an obstacle, the velocities that do not close the gap to it
//! faster than it lasts over the obstacle horizon.

use super::lp::{det, Line, V2};

/// What one robot knows of another (or of itself): where it is and how fast it goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub position: V2,
    pub velocity: V2,
}

/// The ORCA half-plane of `me` against `other`, with `radius` the sum of both radii,
/// `responsibility` the share of the avoidance `me` takes (½ reciprocal, 1 against a robot
/// that will not move), `horizon` (s) how far ahead collisions count and `dt` (s) the
/// control period (how fast an overlap is undone). `away_if_coincident` is the unit vector
/// `me` is pushed along when both stand at the same point with the same velocity (nothing
/// else says which way is away); the caller gives the two robots opposite ones.
pub fn neighbour_line(
    me: &Body,
    other: &Body,
    radius: f64,
    responsibility: f64,
    horizon: f64,
    dt: f64,
    away_if_coincident: V2,
) -> Line {
    let relative_position = other.position - me.position;
    let relative_velocity = me.velocity - other.velocity;
    let distance_sq = relative_position.norm_squared();
    let radius_sq = radius * radius;
    let (direction, u);
    if distance_sq > radius_sq {
        // Apart: the velocity obstacle is the cone of the disc `radius` around the neighbour,
        // cut off at the horizon.
        let w = relative_velocity - relative_position / horizon;
        let w_len_sq = w.norm_squared();
        let dot = w.dot(&relative_position);
        if dot < 0.0 && dot * dot > radius_sq * w_len_sq {
            // Nearest the cut-off circle.
            let w_len = w_len_sq.sqrt();
            let unit_w = if w_len > 0.0 { w / w_len } else { V2::zeros() };
            direction = V2::new(unit_w.y, -unit_w.x);
            u = (radius / horizon - w_len) * unit_w;
        } else {
            // Nearest one of the cone's legs; the right one when both are as near, so that
            // two robots meeting head-on both pass on their own right.
            let leg = (distance_sq - radius_sq).sqrt();
            let p = relative_position;
            direction = if det(p, w) > 0.0 {
                V2::new(p.x * leg - p.y * radius, p.x * radius + p.y * leg) / distance_sq
            } else {
                -V2::new(p.x * leg + p.y * radius, -p.x * radius + p.y * leg) / distance_sq
            };
            u = relative_velocity.dot(&direction) * direction - relative_velocity;
        }
    } else {
        // Overlapping: undo the overlap within one control period.
        let w = relative_velocity - relative_position / dt;
        let w_len = w.norm();
        let unit_w = if w_len > 0.0 {
            w / w_len
        } else if distance_sq > 0.0 {
            -relative_position / distance_sq.sqrt()
        } else {
            away_if_coincident
        };
        direction = V2::new(unit_w.y, -unit_w.x);
        u = (radius / dt - w_len) * unit_w;
    }
    Line {
        point: me.velocity + responsibility * u,
        direction,
    }
}

/// The half-plane of a robot at `position` against a wall or obstacle whose nearest point is
/// `closest`, keeping `radius` from it: the speed toward it at most the gap over `horizon`
/// (or, overlapping, away from it fast enough to undo the overlap within `dt`). `None` when
/// the robot sits on the point (no direction to keep away along).
pub fn static_line(position: V2, closest: V2, radius: f64, horizon: f64, dt: f64) -> Option<Line> {
    let away = position - closest;
    let distance = away.norm();
    if distance <= 1e-9 {
        return None;
    }
    let n = away / distance;
    let gap = distance - radius;
    let time = if gap >= 0.0 { horizon } else { dt };
    // Allowed: v·n ≥ −gap / time.
    Some(Line {
        point: -(gap / time) * n,
        direction: V2::new(n.y, -n.x),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const X: V2 = V2::new(1.0, 0.0);

    fn body(x: f64, y: f64, vx: f64, vy: f64) -> Body {
        Body {
            position: V2::new(x, y),
            velocity: V2::new(vx, vy),
        }
    }

    #[test]
    fn a_head_on_pair_must_turn_each_to_its_own_right() {
        let a = body(-2.0, 0.0, 0.5, 0.0);
        let b = body(2.0, 0.0, -0.5, 0.0);
        let la = neighbour_line(&a, &b, 0.6, 0.5, 4.0, 0.02, X);
        let lb = neighbour_line(&b, &a, 0.6, 0.5, 4.0, 0.02, -X);
        // Both current velocities are forbidden.
        assert!(la.violation(a.velocity) > 0.0 && lb.violation(b.velocity) > 0.0);
        // Turning right (a: −y; b: +y) is allowed, turning left is not.
        assert!(la.violation(V2::new(0.4, -0.3)) <= 0.0 && la.violation(V2::new(0.4, 0.3)) > 0.0);
        assert!(lb.violation(V2::new(-0.4, 0.3)) <= 0.0 && lb.violation(V2::new(-0.4, -0.3)) > 0.0);
    }

    #[test]
    fn robots_far_apart_for_the_horizon_are_not_constrained() {
        let a = body(-10.0, 0.0, 0.5, 0.0);
        let b = body(10.0, 0.0, -0.5, 0.0);
        let l = neighbour_line(&a, &b, 0.6, 0.5, 2.0, 0.02, X);
        assert!(l.violation(a.velocity) <= 0.0);
    }

    #[test]
    fn an_overlap_pushes_apart() {
        let a = body(0.0, 0.0, 0.0, 0.0);
        let b = body(0.3, 0.0, 0.0, 0.0);
        let l = neighbour_line(&a, &b, 0.6, 1.0, 2.0, 0.1, X);
        assert!(l.violation(V2::zeros()) > 0.0);
        assert!(l.violation(V2::new(-3.0, 0.0)) <= 0.0);
    }

    #[test]
    fn two_robots_at_one_point_standing_still_are_pushed_apart_along_the_given_directions() {
        let a = body(1.0, 2.0, 0.0, 0.0);
        let b = a;
        let la = neighbour_line(&a, &b, 0.6, 0.5, 2.0, 0.1, X);
        let lb = neighbour_line(&b, &a, 0.6, 0.5, 2.0, 0.1, -X);
        for l in [la, lb] {
            assert!(l
                .point
                .iter()
                .chain(l.direction.iter())
                .all(|c| c.is_finite()));
            // Standing still is not allowed: they overlap.
            assert!(l.violation(V2::zeros()) > 0.0);
        }
        // a must go +x (away along X), b −x.
        assert!(la.violation(V2::new(3.0, 0.0)) <= 0.0 && la.violation(V2::new(-3.0, 0.0)) > 0.0);
        assert!(lb.violation(V2::new(-3.0, 0.0)) <= 0.0 && lb.violation(V2::new(3.0, 0.0)) > 0.0);
    }

    #[test]
    fn a_wall_limits_the_approach_speed_to_the_gap_over_the_horizon() {
        // Wall at x = 1, robot at 0 with radius 0.2: gap 0.8 m, horizon 2 s → vx ≤ 0.4.
        let l = static_line(V2::zeros(), V2::new(1.0, 0.0), 0.2, 2.0, 0.02).unwrap();
        assert!(l.violation(V2::new(0.39, 5.0)) <= 0.0);
        assert!(l.violation(V2::new(0.41, 0.0)) > 0.0);
        assert!(l.violation(V2::new(-1.0, 0.0)) <= 0.0);
    }
}
