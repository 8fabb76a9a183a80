//! A smooth path through waypoints as flat outputs (`docs/PROTOCOL.md`, "The task's
//! reference": a piecewise polynomial in x and y through the waypoints), driven at a constant
//! cruise speed.
//!
//! Geometry: knots P_0 = the robot's start position, then the waypoints in order. x(u) and y(u)
//! are C² cubic splines in the cumulative chord length u (u_0 = 0, u_{i+1} = u_i + |P_{i+1} − P_i|),
//! which keeps |dP/du| close to 1. The end conditions are natural (second derivative 0) at the
//! last waypoint, and at the start either natural too or clamped to the robot's heading
//! (dP/du(0) = (cos θ, sin θ)), so that the path leaves the way the robot faces. Natural rather
//! than not-a-knot: it is defined for any number of knots (two knots give the straight segment)
//! and ends with zero curvature, so ω is 0 there. The moments M_i = S''(u_i) solve a tridiagonal
//! system (Thomas algorithm).
//!
//! Timing: arc length s(u) = ∫|P'(u)| du (Gauss–Legendre), s(t) = speed·t, so t_f = S / speed.
//! At each time sample u is found from s by Newton's method on s(u) − s, and with
//! u̇ = speed/|P'|, ü = −speed²(P'·P'')/|P'|⁴ (the derivative of u̇ along the motion):
//! ṗ = P' u̇ (|ṗ| = speed exactly) and p̈ = P'' u̇² + P' ü (no tangential acceleration).

use std::fmt;

use nalgebra::{Point2, Vector2};

use super::trajectory::{FlatSample, Reference, SamplingError};

/// Consecutive knots closer than this (m) are duplicates.
pub const MIN_KNOT_SPACING: f64 = 1e-9;

/// The end condition of the spline at the start point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartTangent {
    /// Second derivative zero: the path chooses its own initial direction.
    Natural,
    /// The path leaves in this direction (rad): the robot's heading.
    Heading(f64),
}

/// Why the spline could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SplineError {
    NoWaypoints,
    /// Knot `index` (0 = the start, i = waypoint i − 1) repeats the one before it.
    DuplicatePoint {
        index: usize,
    },
    /// A point or the start heading is not finite.
    NonFinite,
    /// The cruise speed is not positive and finite.
    BadSpeed,
    Sampling(SamplingError),
}

impl fmt::Display for SplineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoWaypoints => write!(f, "a spline needs at least one waypoint"),
            Self::DuplicatePoint { index } => write!(f, "knot {index} repeats the one before it"),
            Self::NonFinite => write!(f, "a point or the start heading is not finite"),
            Self::BadSpeed => write!(f, "the cruise speed must be positive and finite"),
            Self::Sampling(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SplineError {}

const GAUSS_NODES: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683,
    0.0,
    0.538_469_310_105_683,
    0.906_179_845_938_664,
];
const GAUSS_WEIGHTS: [f64; 5] = [
    0.236_926_885_056_189,
    0.478_628_670_499_366,
    0.568_888_888_888_889,
    0.478_628_670_499_366,
    0.236_926_885_056_189,
];
/// Gauss–Legendre pieces per spline segment for the arc-length table.
const PIECES: usize = 8;

/// The C² cubic spline P(u) through the knots, with its arc-length table.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    knots: Vec<Point2<f64>>,
    u: Vec<f64>,
    /// Moments (second derivatives) of x and y at the knots.
    m: Vec<Vector2<f64>>,
    /// Arc length at u_i + j·h_i / PIECES, for every segment i and j = 0..PIECES (flattened).
    arc: Vec<f64>,
}

impl Spline {
    /// The spline from `start` through `waypoints` in order.
    pub fn through(
        start: Point2<f64>,
        waypoints: &[Point2<f64>],
        tangent: StartTangent,
    ) -> Result<Self, SplineError> {
        if waypoints.is_empty() {
            return Err(SplineError::NoWaypoints);
        }
        let knots: Vec<Point2<f64>> = std::iter::once(start)
            .chain(waypoints.iter().copied())
            .collect();
        let heading_finite = !matches!(tangent, StartTangent::Heading(h) if !h.is_finite());
        if !heading_finite || knots.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(SplineError::NonFinite);
        }
        let mut u = vec![0.0];
        for (i, w) in knots.windows(2).enumerate() {
            let chord = (w[1] - w[0]).norm();
            if chord < MIN_KNOT_SPACING {
                return Err(SplineError::DuplicatePoint { index: i + 1 });
            }
            u.push(u[i] + chord);
        }
        let m = moments(&knots, &u, tangent);
        let mut spline = Spline {
            knots,
            u,
            m,
            arc: Vec::new(),
        };
        spline.arc = spline.arc_table();
        Ok(spline)
    }

    /// The knots: the start, then the waypoints.
    pub fn knots(&self) -> &[Point2<f64>] {
        &self.knots
    }

    /// The chord-length parameter at each knot (u_0 = 0).
    pub fn knot_parameters(&self) -> &[f64] {
        &self.u
    }

    /// The moments (P''(u_i), x and y) at each knot.
    pub fn moments(&self) -> &[Vector2<f64>] {
        &self.m
    }

    /// Range of the chord-length parameter: [0, u_max].
    pub fn parameter_length(&self) -> f64 {
        self.u[self.u.len() - 1]
    }

    /// Arc length of the whole spline (m).
    pub fn arc_length(&self) -> f64 {
        self.arc[self.arc.len() - 1]
    }

    /// (P(u), P'(u), P''(u)), u clamped to [0, u_max].
    pub fn eval(&self, u: f64) -> (Point2<f64>, Vector2<f64>, Vector2<f64>) {
        let u = u.clamp(0.0, self.parameter_length());
        let i = self
            .u
            .partition_point(|&k| k <= u)
            .saturating_sub(1)
            .min(self.u.len() - 2);
        let h = self.u[i + 1] - self.u[i];
        let (a, b) = ((self.u[i + 1] - u) / h, (u - self.u[i]) / h); // a + b = 1
        let (p0, p1) = (self.knots[i].coords, self.knots[i + 1].coords);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let p = p0 * a + p1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / 6.0);
        let d = (p1 - p0) / h + (m1 * (3.0 * b * b - 1.0) - m0 * (3.0 * a * a - 1.0)) * (h / 6.0);
        let dd = m0 * a + m1 * b;
        (Point2::from(p), d, dd)
    }

    /// The reference driving the spline at `speed` (m/s) from the start, sampled with a step of at
    /// most `max_dt` (shortened so the grid ends exactly at the last waypoint).
    pub fn reference(&self, speed: f64, max_dt: f64) -> Result<Reference, SplineError> {
        if !(speed > 0.0 && speed.is_finite()) {
            return Err(SplineError::BadSpeed);
        }
        let total = self.arc_length();
        Reference::from_fn(total / speed, max_dt, |t| {
            let (p, d, dd) = self.eval(self.parameter_at((speed * t).min(total)));
            // |P'| ≈ 1 for a chord-length spline; the floor only guards a degenerate cusp.
            let norm = d.norm().max(1e-9);
            let ud = speed / norm;
            let udd = -speed * speed * d.dot(&dd) / norm.powi(4);
            let v = d * ud;
            let a = dd * (ud * ud) + d * udd;
            FlatSample {
                x: p.x,
                y: p.y,
                vx: v.x,
                vy: v.y,
                ax: a.x,
                ay: a.y,
            }
        })
        .map_err(SplineError::Sampling)
    }

    /// ∫_a^b |P'(u)| du, 5-point Gauss–Legendre (a and b within one segment).
    fn integrate(&self, a: f64, b: f64) -> f64 {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        GAUSS_NODES
            .iter()
            .zip(GAUSS_WEIGHTS)
            .map(|(x, w)| w * self.eval(mid + half * x).1.norm())
            .sum::<f64>()
            * half
    }

    fn arc_table(&self) -> Vec<f64> {
        let mut arc = vec![0.0];
        let mut s = 0.0;
        for i in 0..self.u.len() - 1 {
            let h = (self.u[i + 1] - self.u[i]) / PIECES as f64;
            for j in 0..PIECES {
                let a = self.u[i] + j as f64 * h;
                s += self.integrate(a, a + h);
                arc.push(s);
            }
        }
        arc
    }

    fn piece_start(&self, k: usize) -> f64 {
        let (i, j) = (k / PIECES, k % PIECES);
        self.u[i] + (self.u[i + 1] - self.u[i]) * j as f64 / PIECES as f64
    }

    /// The parameter u at arc length s (clamped): Newton on s(u) − s within the table's piece,
    /// falling back to bisection when a step would leave it.
    pub fn parameter_at(&self, s: f64) -> f64 {
        if s.is_nan() || s <= 0.0 {
            return 0.0;
        }
        if s >= self.arc_length() {
            return self.parameter_length();
        }
        let k = self
            .arc
            .partition_point(|&a| a <= s)
            .saturating_sub(1)
            .min(self.arc.len() - 2);
        let mut lo = self.piece_start(k);
        let mut hi = if k + 1 == self.arc.len() - 1 {
            self.parameter_length()
        } else {
            self.piece_start(k + 1)
        };
        let (a, s0) = (lo, self.arc[k]);
        let mut u = lo + (hi - lo) * (s - s0) / (self.arc[k + 1] - s0).max(f64::MIN_POSITIVE);
        for _ in 0..50 {
            let f = s0 + self.integrate(a, u) - s;
            if f.abs() < 1e-13 * s.max(1.0) {
                break;
            }
            if f > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let next = u - f / self.eval(u).1.norm().max(1e-12);
            u = if next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
        }
        u
    }
}

/// The moments M_i = P''(u_i): natural at the end, natural or clamped at the start.
fn moments(p: &[Point2<f64>], u: &[f64], tangent: StartTangent) -> Vec<Vector2<f64>> {
    let n = p.len();
    let h: Vec<f64> = u.windows(2).map(|w| w[1] - w[0]).collect();
    let slope: Vec<Vector2<f64>> = (0..n - 1).map(|i| (p[i + 1] - p[i]) / h[i]).collect();
    // Row i: sub[i] M_{i−1} + diag[i] M_i + sup[i] M_{i+1} = rhs[i].
    let (mut sub, mut diag, mut sup, mut rhs) = (
        vec![0.0; n],
        vec![1.0; n],
        vec![0.0; n],
        vec![Vector2::zeros(); n],
    );
    for i in 1..n - 1 {
        sub[i] = h[i - 1];
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        sup[i] = h[i];
        rhs[i] = (slope[i] - slope[i - 1]) * 6.0;
    }
    if let StartTangent::Heading(theta) = tangent {
        // P'(0) = (P_1 − P_0)/h_0 − h_0 (2 M_0 + M_1)/6 = (cos θ, sin θ).
        diag[0] = 2.0 * h[0];
        sup[0] = h[0];
        rhs[0] = (slope[0] - Vector2::new(theta.cos(), theta.sin())) * 6.0;
    }
    // Thomas algorithm; the system is diagonally dominant.
    for i in 1..n {
        let w = sub[i] / diag[i - 1];
        diag[i] -= w * sup[i - 1];
        let prev = rhs[i - 1];
        rhs[i] -= prev * w;
    }
    let mut m = vec![Vector2::zeros(); n];
    m[n - 1] = rhs[n - 1] / diag[n - 1];
    for i in (0..n - 1).rev() {
        m[i] = (rhs[i] - m[i + 1] * sup[i]) / diag[i];
    }
    m
}

#[cfg(test)]
mod tests;
