//! The linear programs of ORCA (van den Berg et al. 2011, as RVO2 implements them): the
//! velocity nearest a target inside a speed circle and a set of half-planes, and, when the
//! half-planes leave nothing, the velocity that violates the soft ones least.

use nalgebra::Vector2;

pub type V2 = Vector2<f64>;

/// Below this, two directions are parallel.
const EPS: f64 = 1e-9;

/// A half-plane of allowed velocities: those on the left of `direction` through `point`
/// (`det(direction, v − point) ≥ 0`). `direction` is a unit vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub point: V2,
    pub direction: V2,
}

impl Line {
    /// How far `v` lies on the wrong side (≤ 0: allowed).
    pub fn violation(&self, v: V2) -> f64 {
        det(self.direction, self.point - v)
    }
}

/// The 2-D cross product.
pub fn det(a: V2, b: V2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// What the optimum is nearest to.
#[derive(Clone, Copy)]
enum Goal {
    /// A velocity.
    Point(V2),
    /// As far as possible along a unit direction.
    Direction(V2),
}

/// The velocity within `max_speed` that satisfies every line and is nearest `target`; if
/// the lines leave nothing, the first `rigid` of them (walls, obstacles) are kept and the
/// others are violated as little as possible (the largest violation minimised). `scratch`
/// is reused storage.
pub fn solve(
    lines: &[Line],
    rigid: usize,
    max_speed: f64,
    target: V2,
    scratch: &mut Vec<Line>,
) -> V2 {
    let mut result = V2::zeros();
    let failed = program_2d(lines, max_speed, Goal::Point(target), &mut result);
    if failed < lines.len() {
        program_3d(lines, rigid, failed, max_speed, &mut result, scratch);
    }
    result
}

/// The optimum on line `i`, within the speed circle and lines `..i`; `false` if none.
fn program_1d(lines: &[Line], i: usize, max_speed: f64, goal: Goal, result: &mut V2) -> bool {
    let line = lines[i];
    let dot = line.point.dot(&line.direction);
    let discriminant = dot * dot + max_speed * max_speed - line.point.norm_squared();
    if discriminant < 0.0 {
        return false;
    }
    let root = discriminant.sqrt();
    let (mut t_left, mut t_right) = (-dot - root, -dot + root);
    for other in &lines[..i] {
        let denominator = det(line.direction, other.direction);
        let numerator = det(other.direction, line.point - other.point);
        if denominator.abs() <= EPS {
            if numerator < 0.0 {
                return false;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            t_right = t_right.min(t);
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return false;
        }
    }
    let t = match goal {
        Goal::Direction(d) if d.dot(&line.direction) > 0.0 => t_right,
        Goal::Direction(_) => t_left,
        Goal::Point(p) => line.direction.dot(&(p - line.point)).clamp(t_left, t_right),
    };
    *result = line.point + t * line.direction;
    true
}

/// The optimum over all lines; returns the index of the first line that left nothing
/// (`lines.len()` if none), `result` then holding the optimum of the lines before it.
fn program_2d(lines: &[Line], max_speed: f64, goal: Goal, result: &mut V2) -> usize {
    *result = match goal {
        Goal::Direction(d) => d * max_speed,
        Goal::Point(p) if p.norm_squared() > max_speed * max_speed => p.normalize() * max_speed,
        Goal::Point(p) => p,
    };
    for i in 0..lines.len() {
        if lines[i].violation(*result) > 0.0 {
            let before = *result;
            if !program_1d(lines, i, max_speed, goal, result) {
                *result = before;
                return i;
            }
        }
    }
    lines.len()
}

/// From line `begin` on (the first `rigid` lines always kept): the velocity whose largest
/// violation of the other lines is least.
fn program_3d(
    lines: &[Line],
    rigid: usize,
    begin: usize,
    max_speed: f64,
    result: &mut V2,
    scratch: &mut Vec<Line>,
) {
    let mut distance = 0.0;
    for i in begin..lines.len() {
        let line = lines[i];
        if line.violation(*result) <= distance {
            continue;
        }
        scratch.clear();
        scratch.extend_from_slice(&lines[..rigid.min(i)]);
        for other in &lines[rigid.min(i)..i] {
            let denominator = det(line.direction, other.direction);
            let point = if denominator.abs() <= EPS {
                if line.direction.dot(&other.direction) > 0.0 {
                    continue;
                }
                0.5 * (line.point + other.point)
            } else {
                line.point
                    + (det(other.direction, line.point - other.point) / denominator)
                        * line.direction
            };
            let direction = (other.direction - line.direction).normalize();
            scratch.push(Line { point, direction });
        }
        let before = *result;
        let inward = V2::new(-line.direction.y, line.direction.x);
        if program_2d(scratch, max_speed, Goal::Direction(inward), result) < scratch.len() {
            *result = before;
        }
        distance = line.violation(*result);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(point: [f64; 2], direction: [f64; 2]) -> Line {
        Line {
            point: V2::new(point[0], point[1]),
            direction: V2::new(direction[0], direction[1]).normalize(),
        }
    }

    #[test]
    fn an_allowed_target_is_kept_and_a_fast_one_capped() {
        let mut s = Vec::new();
        let target = V2::new(0.3, 0.1);
        assert_eq!(solve(&[], 0, 1.0, target, &mut s), target);
        let v = solve(&[], 0, 1.0, V2::new(3.0, 4.0), &mut s);
        assert!((v - V2::new(0.6, 0.8)).norm() < 1e-12);
    }

    #[test]
    fn a_target_beyond_one_line_is_projected_onto_it() {
        // Allowed: x ≤ 0.2 (left of the direction (0, 1) through (0.2, 0) is x < 0.2).
        let lines = [line([0.2, 0.0], [0.0, 1.0])];
        let v = solve(&lines, 0, 1.0, V2::new(0.5, 0.3), &mut Vec::new());
        assert!((v - V2::new(0.2, 0.3)).norm() < 1e-12, "{v:?}");
    }

    #[test]
    fn two_lines_meet_at_their_corner() {
        // x ≤ 0.2 and y ≤ 0.1.
        let lines = [line([0.2, 0.0], [0.0, 1.0]), line([0.0, 0.1], [-1.0, 0.0])];
        let v = solve(&lines, 0, 1.0, V2::new(0.5, 0.5), &mut Vec::new());
        assert!((v - V2::new(0.2, 0.1)).norm() < 1e-12, "{v:?}");
    }

    #[test]
    fn contradicting_soft_lines_are_violated_least() {
        // x ≥ 0.5 and x ≤ −0.5: nothing is allowed; the least worst is x = 0.
        let lines = [line([0.5, 0.0], [0.0, -1.0]), line([-0.5, 0.0], [0.0, 1.0])];
        let v = solve(&lines, 0, 1.0, V2::new(0.0, 0.0), &mut Vec::new());
        assert!(v.x.abs() < 1e-9, "{v:?}");
        assert!(lines.iter().all(|l| (l.violation(v) - 0.5).abs() < 1e-9));
    }

    #[test]
    fn a_rigid_line_is_kept_when_soft_ones_contradict_it() {
        // Rigid: x ≤ −0.5. Soft: x ≥ 0.5.
        let lines = [line([-0.5, 0.0], [0.0, 1.0]), line([0.5, 0.0], [0.0, -1.0])];
        let v = solve(&lines, 1, 1.0, V2::new(0.0, 0.0), &mut Vec::new());
        assert!(lines[0].violation(v) <= 1e-12, "{v:?}");
    }
}
