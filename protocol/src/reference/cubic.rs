//! The course's trajectory generation (`docs/PROTOCOL.md`, "The task's reference";
//! `docs/CONTROL.md`, differential flatness of the unicycle): x(t) and y(t) as cubics in the basis 1, t, t², t³ (8 coefficients) meeting
//! a pose and a speed at t = 0 and at t = t_f.
//!
//! The boundary conditions are x(0) = x0, ẋ(0) = V0 cos θ0, x(t_f) = xf, ẋ(t_f) = Vf cos θf,
//! and the same for y with sin. The 8×8 system is block diagonal with two identical 4×4 blocks
//!
//! ```text
//! | 1  0   0     0     | |a0|   | x0 |
//! | 0  1   0     0     | |a1| = | ẋ0 |
//! | 1  tf  tf²   tf³   | |a2|   | xf |
//! | 0  1   2tf   3tf²  | |a3|   | ẋf |
//! ```
//!
//! so it is solved once (LU, nalgebra) with x and y as two right-hand sides.
//!
//! The speeds must be positive: at V = 0 the heading is undefined (the flat outputs carry no
//! θ), and a negative V would make the reference drive backwards, whose heading
//! atan2(ẏ, ẋ) = θ + π contradicts the boundary pose ([`Reference`] is forward-only).

use std::fmt;

use nalgebra::{Matrix4, Matrix4x2};

use super::trajectory::{FlatSample, Reference, SamplingError};
use crate::scenario::Pose;

/// A boundary condition: pose and forward speed (> 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryState {
    pub pose: Pose,
    pub speed: f64,
}

impl BoundaryState {
    pub const fn new(x: f64, y: f64, theta: f64, speed: f64) -> Self {
        Self {
            pose: Pose::new(x, y, theta),
            speed,
        }
    }
}

/// Which boundary a [`CubicError`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Start,
    Final,
}

/// Why the cubic could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CubicError {
    /// V = 0 at that end: the heading is undefined.
    ZeroSpeed(End),
    /// V < 0 at that end: references drive forward.
    NegativeSpeed(End),
    /// t_f ≤ 0 or not finite.
    BadDuration,
    /// A boundary value is not finite.
    NonFinite(End),
    /// The linear system could not be solved (t_f too small for f64).
    Singular,
}

impl fmt::Display for CubicError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroSpeed(e) => write!(f, "{e:?} speed is zero: the heading is undefined"),
            Self::NegativeSpeed(e) => {
                write!(f, "{e:?} speed is negative: references drive forward")
            }
            Self::BadDuration => write!(f, "the duration must be positive and finite"),
            Self::NonFinite(e) => write!(f, "{e:?} boundary condition is not finite"),
            Self::Singular => write!(f, "the boundary-value system is singular"),
        }
    }
}

impl std::error::Error for CubicError {}

/// x(t) = Σ cx[i] tⁱ, y(t) = Σ cy[i] tⁱ on [0, t_f].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicTrajectory {
    pub cx: [f64; 4],
    pub cy: [f64; 4],
    pub duration: f64,
}

impl CubicTrajectory {
    /// Solves the boundary-value problem from `start` to `end` in `duration` seconds.
    pub fn solve(
        start: BoundaryState,
        end: BoundaryState,
        duration: f64,
    ) -> Result<Self, CubicError> {
        check(&start, End::Start)?;
        check(&end, End::Final)?;
        if !(duration > 0.0 && duration.is_finite()) {
            return Err(CubicError::BadDuration);
        }
        let tf = duration;
        #[rustfmt::skip]
        let m = Matrix4::new(
            1.0, 0.0, 0.0,      0.0,
            0.0, 1.0, 0.0,      0.0,
            1.0, tf,  tf * tf,  tf * tf * tf,
            0.0, 1.0, 2.0 * tf, 3.0 * tf * tf,
        );
        let (s0, c0) = start.pose.theta.sin_cos();
        let (sf, cf) = end.pose.theta.sin_cos();
        #[rustfmt::skip]
        let rhs = Matrix4x2::new(
            start.pose.x,      start.pose.y,
            start.speed * c0,  start.speed * s0,
            end.pose.x,        end.pose.y,
            end.speed * cf,    end.speed * sf,
        );
        let sol = m.lu().solve(&rhs).ok_or(CubicError::Singular)?;
        if sol.iter().any(|v| !v.is_finite()) {
            return Err(CubicError::Singular);
        }
        let col = |j: usize| [sol[(0, j)], sol[(1, j)], sol[(2, j)], sol[(3, j)]];
        Ok(Self {
            cx: col(0),
            cy: col(1),
            duration,
        })
    }

    /// The flat outputs and their derivatives at time t, evaluated analytically (t is not
    /// clamped: beyond [0, t_f] this is the polynomial's extrapolation).
    pub fn flat_at(&self, t: f64) -> FlatSample {
        let (x, vx, ax) = eval(&self.cx, t);
        let (y, vy, ay) = eval(&self.cy, t);
        FlatSample {
            x,
            y,
            vx,
            vy,
            ax,
            ay,
        }
    }

    /// Samples the cubic on [0, t_f] with a step of at most `max_dt` (shortened so the grid
    /// ends exactly at t_f; see [`Reference::from_fn`]).
    pub fn reference(&self, max_dt: f64) -> Result<Reference, SamplingError> {
        Reference::from_fn(self.duration, max_dt, |t| self.flat_at(t))
    }
}

fn check(b: &BoundaryState, end: End) -> Result<(), CubicError> {
    let p = &b.pose;
    if ![p.x, p.y, p.theta, b.speed].iter().all(|v| v.is_finite()) {
        return Err(CubicError::NonFinite(end));
    }
    if b.speed == 0.0 {
        return Err(CubicError::ZeroSpeed(end));
    }
    if b.speed < 0.0 {
        return Err(CubicError::NegativeSpeed(end));
    }
    Ok(())
}

/// (p(t), p'(t), p''(t)) of p = c0 + c1 t + c2 t² + c3 t³, by Horner.
fn eval(c: &[f64; 4], t: f64) -> (f64, f64, f64) {
    let p = c[0] + t * (c[1] + t * (c[2] + t * c[3]));
    let d = c[1] + t * (2.0 * c[2] + t * 3.0 * c[3]);
    let dd = 2.0 * c[2] + 6.0 * c[3] * t;
    (p, d, dd)
}

#[cfg(test)]
mod tests;
