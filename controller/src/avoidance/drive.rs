//! The differential drive's (V, ω) and the planar velocity ORCA works with.
//!
//! A (V, ω) command moves the robot along its heading: its velocity is V·(cos θ, sin θ).
//! Back, a velocity u that ORCA chose is driven as the non-holonomic robot can (a simpler
//! adaptation than NH-ORCA's tracking-error bound, with the radius margin taking up the
//! difference): turn toward u (or, if u points behind, turn its back toward it and reverse)
//! at ω = φ / [`ALIGN_TIME`], and drive at the part of u along the heading, V = |u| cos φ,
//! moved into the range of speeds along the heading that the half-planes allow, if they allow
//! any.

use fleet_protocol::angle::wrap;
use fleet_protocol::reference::Limits;

use super::lp::{det, Line, V2};
use crate::laws::Command;

/// The heading error toward the chosen velocity is closed in about this long (s).
pub const ALIGN_TIME: f64 = 0.4;

/// Below this fraction of v_max a chosen velocity is too slow to steer by: the robot turns as
/// the task law asks (turning in place never brings its circle closer to anything) and
/// creeps at the part of the velocity along its heading. Steering by a crawl makes a robot
/// pressed against a parked neighbour flip between the law's turn and the opposite one.
pub const CREEP: f64 = 0.1;

/// The unit heading of θ.
pub fn heading(theta: f64) -> V2 {
    V2::new(theta.cos(), theta.sin())
}

/// The planar velocity of a robot with heading `theta` driving `command`.
pub fn velocity_of(theta: f64, command: Command) -> V2 {
    command.v * heading(theta)
}

/// The (V, ω) that drives a robot with heading `theta` at the velocity `u`, within `limits`;
/// `preferred` is the task law's command (its ω is kept when `u` is a stop); `lines` the
/// half-planes `u` was chosen in.
pub fn command_for(
    theta: f64,
    u: V2,
    preferred: Command,
    limits: &Limits,
    lines: &[Line],
) -> Command {
    let speed = u.norm();
    let omega_max = limits.omega_max;
    let phi = wrap(u.y.atan2(u.x) - theta);
    if speed < CREEP * limits.v_max {
        let omega = preferred.omega.clamp(-omega_max, omega_max);
        let v = if speed > 0.0 { speed * phi.cos() } else { 0.0 };
        return Command::new(allowed(heading(theta), v, lines, limits.v_max), omega);
    }
    // Forward toward u, or backward when u points behind.
    let turn = if phi.abs() <= std::f64::consts::FRAC_PI_2 {
        phi
    } else {
        wrap(phi + std::f64::consts::PI)
    };
    let omega = (turn / ALIGN_TIME).clamp(-omega_max, omega_max);
    let v = (speed * phi.cos()).clamp(-limits.v_max, limits.v_max);
    Command::new(allowed(heading(theta), v, lines, limits.v_max), omega)
}

/// A robot driving head-on into something that stands still: the task law's turn if it turns
/// (at least [`CREEP`] of ω_max: turning in place is always safe), else a turn to the right
/// at ω_max (a side taken from `u`, the allowed velocity nearest the preferred one, flips
/// from tick to tick when the robot points straight at what blocks it); creeping at the part
/// of `u` along the heading.
pub fn turn_aside(
    theta: f64,
    u: V2,
    preferred: Command,
    limits: &Limits,
    lines: &[Line],
) -> Command {
    let h = heading(theta);
    let side = if preferred.omega.abs() >= CREEP * limits.omega_max {
        preferred.omega.signum()
    } else {
        -1.0
    };
    let v = u.dot(&h).clamp(-limits.v_max, limits.v_max);
    Command::new(allowed(h, v, lines, limits.v_max), side * limits.omega_max)
}

/// `v` moved into the speeds along `h` that the half-planes allow, if they allow any.
fn allowed(h: V2, v: f64, lines: &[Line], v_max: f64) -> f64 {
    match allowed_speeds(h, lines, v_max) {
        Some((lo, hi)) => v.clamp(lo, hi),
        None => v,
    }
}

/// The speeds s in [−v_max, v_max] for which s·h lies in every half-plane; `None` if none.
pub fn allowed_speeds(h: V2, lines: &[Line], v_max: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (-v_max, v_max);
    for line in lines {
        // det(d, s·h − p) ≥ 0  ⇔  s·det(d, h) ≥ det(d, p).
        let a = det(line.direction, h);
        let b = det(line.direction, line.point);
        if a.abs() < 1e-12 {
            if b > 0.0 {
                return None;
            }
        } else if a > 0.0 {
            lo = lo.max(b / a);
        } else {
            hi = hi.min(b / a);
        }
        if lo > hi {
            return None;
        }
    }
    Some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: Limits = Limits {
        v_max: 0.5,
        omega_max: 1.0,
    };

    #[test]
    fn a_velocity_ahead_is_driven_forward_and_one_behind_in_reverse() {
        let c = command_for(0.0, V2::new(0.4, 0.0), Command::ZERO, &L, &[]);
        assert_eq!(c, Command::new(0.4, 0.0));
        let c = command_for(0.0, V2::new(-0.4, 0.0), Command::ZERO, &L, &[]);
        assert!((c.v + 0.4).abs() < 1e-12 && c.omega.abs() < 1e-12, "{c:?}");
        // To the left and a little ahead: forward, slower, turning left.
        let c = command_for(0.0, V2::new(0.2, 0.2), Command::ZERO, &L, &[]);
        assert!((c.v - 0.2).abs() < 1e-12 && c.omega > 0.0, "{c:?}");
    }

    #[test]
    fn a_crawl_keeps_the_laws_turn() {
        let c = command_for(0.0, V2::zeros(), Command::new(0.3, 0.7), &L, &[]);
        assert_eq!(c, Command::new(0.0, 0.7));
        let c = command_for(0.0, V2::new(0.0, -0.02), Command::new(0.3, 0.7), &L, &[]);
        assert!(c.v.abs() < 1e-12 && c.omega == 0.7, "{c:?}");
    }

    #[test]
    fn the_speed_along_the_heading_is_kept_in_the_allowed_range() {
        // Allowed: vx ≤ 0.1.
        let lines = [Line {
            point: V2::new(0.1, 0.0),
            direction: V2::new(0.0, 1.0),
        }];
        assert_eq!(
            allowed_speeds(V2::new(1.0, 0.0), &lines, 0.5),
            Some((-0.5, 0.1))
        );
        let c = command_for(0.0, V2::new(0.3, 0.0), Command::ZERO, &L, &lines);
        assert!((c.v - 0.1).abs() < 1e-12);
    }
}
