//! Trajectory tracking for the flat unicycle by dynamic feedback linearisation
//! (`docs/CONTROL.md`, "The flatness tracker"; q = 2 derivatives of the flat outputs).
//!
//! With the speed V made a state (an integrator, V̇ = a), the unicycle's second derivatives are
//! ẍ = a cos θ − V ω sin θ, ÿ = a sin θ + V ω cos θ: linear in (a, ω) through the matrix
//! J = [[cos θ, −V sin θ], [sin θ, V cos θ]], det J = V. Choosing (ẍ, ÿ) = (u1, u2) with
//!
//!   u1 = ẍ_d + kp_x (x_d − x) + kd_x (ẋ_d − V cos θ)
//!   u2 = ÿ_d + kp_y (y_d − y) + kd_y (ẏ_d − V sin θ)
//!
//! makes each position error obey ë + kd ė + kp e = 0 (exponentially stable for kp, kd > 0), and
//! J⁻¹ gives a = cos θ u1 + sin θ u2, ω = (−sin θ u1 + cos θ u2)/V; then V ← V + a·dt.
//!
//! Details:
//! - ω is computed with the V of the previous step, as in the course's homework; the command
//!   is (V after the update, ω).
//! - Singular at V = 0: the division uses V where |V| ≥ v_floor and ±v_floor (the sign of the
//!   reference's speed, i.e. + for this crate's forward references) where |V| < v_floor. So there
//!   is never a division by zero, and no jump as V rises from rest: ω = u⊥/v_floor there, which
//!   is small when the lateral error and the reference's lateral acceleration are. Start V from
//!   the reference's speed at t = 0 (or from the measured speed) rather than 0 when it moves.
//! - Anti-windup: the integrated V is clamped to ±v_max, so it never runs away from what the
//!   robot can do; the command is then saturated with [`saturate`] (clips ω).
//! - The integrated V is controller state: [`FlatnessTracker::state`] and
//!   [`FlatnessTracker::from_state`] carry it across a live swap exactly.
//! - A non-finite input (pose, reference, dt) gives the zero command and leaves the state as it
//!   was.

use fleet_protocol::reference::trajectory::RefPoint;
use fleet_protocol::scenario::Pose;

use super::limits::{saturate, Limits};
use super::Command;

/// Gains of the tracking law (kp, kd > 0 for x and y) and the speed floor for the division.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatnessGains {
    /// Position gains [kp_x, kp_y] (1/s²).
    pub kp: [f64; 2],
    /// Velocity gains [kd_x, kd_y] (1/s).
    pub kd: [f64; 2],
    /// Smallest |V| (m/s) divided by, > 0; e.g. 0.05·v_max.
    pub v_floor: f64,
}

/// The tracker's state: the integrated speed V (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatnessState {
    pub v: f64,
}

/// The dynamic feedback linearisation tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatnessTracker {
    pub gains: FlatnessGains,
    state: FlatnessState,
}

impl FlatnessTracker {
    /// A tracker whose integrated speed starts at `initial_speed`: the reference's V at t = 0,
    /// or the robot's measured speed.
    pub fn new(gains: FlatnessGains, initial_speed: f64) -> Self {
        Self::from_state(gains, FlatnessState { v: initial_speed })
    }

    /// A tracker continuing from a frozen state.
    pub fn from_state(gains: FlatnessGains, state: FlatnessState) -> Self {
        let v = if state.v.is_finite() { state.v } else { 0.0 };
        Self {
            gains,
            state: FlatnessState { v },
        }
    }

    /// The state to freeze (for a live swap).
    pub fn state(&self) -> FlatnessState {
        self.state
    }

    /// One control step: the command for the robot at `pose` tracking `reference` (the reference
    /// at the current time), integrating V over `dt`, saturated to `limits`.
    pub fn update(
        &mut self,
        pose: Pose,
        reference: &RefPoint,
        dt: f64,
        limits: &Limits,
    ) -> Command {
        let g = &self.gains;
        let v = self.state.v;
        let (s, c) = pose.theta.sin_cos();
        let u1 = reference.ax + g.kp[0] * (reference.x - pose.x) + g.kd[0] * (reference.vx - v * c);
        let u2 = reference.ay + g.kp[1] * (reference.y - pose.y) + g.kd[1] * (reference.vy - v * s);
        let a = c * u1 + s * u2;
        let omega = (-s * u1 + c * u2) / self.divisor(reference.v);
        let v_next = (v + a * dt).clamp(-limits.v_max, limits.v_max);
        if !(omega.is_finite() && v_next.is_finite() && dt.is_finite()) {
            return Command::ZERO;
        }
        self.state.v = v_next;
        saturate(limits, Command::new(v_next, omega))
    }

    /// V where |V| ≥ v_floor, else v_floor in the sign of the reference's speed.
    fn divisor(&self, reference_speed: f64) -> f64 {
        let floor = self.gains.v_floor.abs().max(f64::MIN_POSITIVE);
        if self.state.v.abs() >= floor {
            self.state.v
        } else if reference_speed < 0.0 {
            -floor
        } else {
            floor
        }
    }
}

#[cfg(test)]
mod tests;
