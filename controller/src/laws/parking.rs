//! Pose stabilisation ("parking"), Aicardi–Casalino–Bicchi–Balestrino 1995, as
//! `docs/CONTROL.md` states it (with V = k1·ρ·cos α: without ρ in V the ω below would not cancel
//! the Lyapunov function's cross term; docs/CONTROL.md, "Why ρ is in V").

use nalgebra::{Isometry2, Point2, Vector2};

use fleet_protocol::angle::{sinc, wrap};
use fleet_protocol::scenario::{ParkingSettings, Pose};

use super::limits::{saturate, Limits};
use super::Command;

/// The robot in the goal's polar coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polar {
    /// Distance to the goal.
    pub rho: f64,
    /// Bearing error: wrap(atan2(y', x') − θ' + π).
    pub alpha: f64,
    /// wrap(α + θ').
    pub delta: f64,
    /// Heading error in the goal frame, wrap(θ − θ_g).
    pub heading_error: f64,
}

/// Expresses `pose` in the frame of `goal`, in polar coordinates.
pub fn polar(pose: Pose, goal: Pose) -> Polar {
    let goal_frame = Isometry2::new(Vector2::new(goal.x, goal.y), goal.theta);
    let local = goal_frame.inverse_transform_point(&Point2::new(pose.x, pose.y));
    let heading_error = wrap(pose.theta - goal.theta);
    let rho = local.coords.norm();
    // atan2(0, 0) = 0: at ρ = 0 the angles are meaningless, and the law below does not use them.
    let alpha = wrap(local.y.atan2(local.x) - heading_error + std::f64::consts::PI);
    Polar {
        rho,
        alpha,
        delta: wrap(alpha + heading_error),
        heading_error,
    }
}

/// L = ½ρ² + ½(α² + k3 δ²): non-increasing along the unsaturated closed loop of the ideal
/// unicycle.
pub fn lyapunov(p: &Polar, k3: f64) -> f64 {
    0.5 * p.rho * p.rho + 0.5 * (p.alpha * p.alpha + k3 * p.delta * p.delta)
}

/// What the law decided, besides the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParkingMode {
    /// Within both tolerances: command zero.
    Parked,
    /// On the goal position but facing the wrong way: turn in place.
    TurnInPlace,
    /// The polar law.
    Approach,
}

/// The unsaturated polar law: V = k1 ρ cos α, ω = k2 α + k1 (sin α cos α / α)(α + k3 δ).
pub fn polar_law(p: &Polar, g: &ParkingSettings) -> Command {
    let v = g.k1 * p.rho * p.alpha.cos();
    let omega = g.k2 * p.alpha + g.k1 * sinc(p.alpha) * p.alpha.cos() * (p.alpha + g.k3 * p.delta);
    Command::new(v, omega)
}

/// The parking command for a robot at `pose` with goal `goal`, saturated to `limits`. The gains
/// (all > 0) and the tolerances that say "parked" are the scenario's `[controller.parking]`.
///
/// Singular places: at α = 0 sin α / α → 1; α = ±π is an ordinary value of `wrap`; at ρ below
/// the position tolerance the polar angles lose their meaning (atan2(0, 0)), so the robot turns
/// in place on its heading error instead (V = 0, ω = −k2·θ'), which is also what parks a
/// robot that starts on its goal position facing the wrong way.
pub fn parking_command(
    pose: Pose,
    goal: Pose,
    g: &ParkingSettings,
    limits: &Limits,
) -> (Command, ParkingMode) {
    let p = polar(pose, goal);
    if p.rho < g.position_tolerance {
        if p.heading_error.abs() < g.heading_tolerance {
            return (Command::ZERO, ParkingMode::Parked);
        }
        let turn = Command::new(0.0, -g.k2 * p.heading_error);
        return (saturate(limits, turn), ParkingMode::TurnInPlace);
    }
    (saturate(limits, polar_law(&p, g)), ParkingMode::Approach)
}

#[cfg(test)]
mod tests;
