//! Per-point time scaling for the bounds |V| ≤ V_max, |ω| ≤ ω_max (`docs/PROTOCOL.md`, "The
//! task's reference", time scaling): the same geometric path, retimed so that it is slowed exactly where it is
//! infeasible and keeps its timing elsewhere.
//!
//! At each sample k the feasible speed is Ṽ_k = min(V_k, m·V_max, m·ω_max·V_k/|ω_k|), with m
//! the margin (< 1 leaves the tracker's feedback headroom). The course's new time is
//! τ(s) = ∫ ds/Ṽ. This module evaluates that integral after the change of variable ds = V dt
//! to the reference's own time: τ(t) = ∫ g dt with g = V/Ṽ ≥ 1, trapezoid on the time grid.
//! It is the same integral, but where the reference is at rest (V = 0: ds = 0 and Ṽ = 0) the
//! integrand of the s form is 0/0, while g is simply 1 there (a point at rest is feasible), so
//! a trajectory that starts or ends at rest keeps its timing exactly.
//!
//! Between grid points g is linear in t, so τ(t) is quadratic and is inverted exactly. The
//! retimed flat outputs at a new time τ, with t = t(τ) and λ = 1/g = dt/dτ, are
//!   p(τ) = p(t),   p'(τ) = ṗ(t)·λ,   p''(τ) = p̈(t)·λ² + ṗ(t)·λ̇·λ   (λ̇ = dλ/dt = −ġ/g²),
//! with p, ṗ, p̈ interpolated linearly between the original samples. So every new position lies
//! on the original polyline, V' = V·λ ≤ m·V_max holds between the grid points too, and
//! ω' = ω·λ holds at the grid points (between them, up to the interpolation's O(dt²)).
//!
//! Floor: where V is tiny and |ω| large (the reference turns almost in place, or V just above
//! [`SPEED_EPS`] with a noisy ω), Ṽ = m·ω_max·V/|ω| would stall the retimed reference for as
//! long as that ω says. So Ṽ is never lowered below min(V, v_floor): where the floor wins, the
//! ω bound is not met — only on curves of radius V/|ω| below v_floor/(m·ω_max), ≈ 1 mm with the
//! default 1e-3 m/s and ω_max = 1. (A smooth start from rest needs no floor: ω = θ̇ stays
//! finite there, and at V = 0 itself g = 1.)
//!
//! Optional acceleration limit a_max (the margin applies to it too): a forward pass
//! Ṽ_{k+1} ≤ √(Ṽ_k² + 2·m·a_max·Δs_k) then a backward pass Ṽ_k ≤ √(Ṽ_{k+1}² + 2·m·a_max·Δs_k)
//! over the arc-length steps Δs_k of the polyline, before the floor. This bounds the change of
//! speed along the path, |dV/dτ| ≤ m·a_max (up to the O(dt) of timing it on the t grid); the
//! end speeds are kept if the bounds allow them, so a reference that starts at rest still does.
//! Samples at rest take λ of an adjacent moving sample (λ = 1 if none), so a start from rest
//! under the limit has no kink in its timing.

use std::fmt;

use super::limits::Limits;
use super::trajectory::{FlatSample, Reference, SamplingError, SPEED_EPS};

/// Default lowest speed (m/s) that time scaling slows a moving sample to.
pub const DEFAULT_V_FLOOR: f64 = 1e-3;

/// Options of the scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeScaling {
    /// Fraction of the limits to scale to, in (0, 1].
    pub margin: f64,
    /// Optional limit on the rate of change of speed along the path (m/s²).
    pub a_max: Option<f64>,
    /// Lowest speed (m/s) a moving sample is slowed to; below m·v_max.
    pub v_floor: f64,
}

impl TimeScaling {
    /// `margin`, no acceleration limit, the default floor.
    pub const fn new(margin: f64) -> Self {
        Self {
            margin,
            a_max: None,
            v_floor: DEFAULT_V_FLOOR,
        }
    }
}

/// Why the scaling was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScalingError {
    /// The margin is not in (0, 1].
    BadMargin,
    /// A speed limit is not positive (infinite is allowed: no limit).
    BadLimits,
    /// a_max is not positive.
    BadAcceleration,
    /// v_floor is not in (0, m·v_max).
    BadFloor,
    Sampling(SamplingError),
}

impl fmt::Display for ScalingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadMargin => write!(f, "the margin must be in (0, 1]"),
            Self::BadLimits => write!(f, "the limits must be positive"),
            Self::BadAcceleration => write!(f, "the acceleration limit must be positive"),
            Self::BadFloor => write!(f, "the speed floor must be positive and below margin·v_max"),
            Self::Sampling(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ScalingError {}

/// Ṽ_k at every sample: the bounds, the optional acceleration passes, then the floor.
pub fn feasible_speeds(
    reference: &Reference,
    limits: &Limits,
    options: &TimeScaling,
) -> Result<Vec<f64>, ScalingError> {
    check(limits, options)?;
    let m = options.margin;
    let mut speeds: Vec<f64> = reference
        .samples()
        .iter()
        .map(|p| {
            let turn = if p.omega != 0.0 {
                m * limits.omega_max * p.v / p.omega.abs()
            } else {
                f64::INFINITY
            };
            p.v.min(m * limits.v_max).min(turn)
        })
        .collect();
    if let Some(a_max) = options.a_max {
        let ds: Vec<f64> = reference
            .path()
            .arc_lengths()
            .windows(2)
            .map(|w| w[1] - w[0])
            .collect();
        let two_a = 2.0 * m * a_max;
        for k in 0..ds.len() {
            speeds[k + 1] = speeds[k + 1].min((speeds[k] * speeds[k] + two_a * ds[k]).sqrt());
        }
        for k in (0..ds.len()).rev() {
            speeds[k] = speeds[k].min((speeds[k + 1] * speeds[k + 1] + two_a * ds[k]).sqrt());
        }
    }
    for (s, p) in speeds.iter_mut().zip(reference.samples()) {
        *s = s.max(p.v.min(options.v_floor));
    }
    Ok(speeds)
}

/// The reference retimed to the limits (see the module documentation); the output grid step is
/// at most the input's, shortened so the last sample is exactly at the new duration.
pub fn scale(
    reference: &Reference,
    limits: &Limits,
    options: &TimeScaling,
) -> Result<Reference, ScalingError> {
    let speeds = feasible_speeds(reference, limits, options)?;
    let samples = reference.samples();
    if samples.len() < 2 {
        return Ok(reference.clone());
    }
    let dt = reference.dt();
    let moving = |k: usize| samples[k].v >= SPEED_EPS;
    let ratio = |k: usize| (speeds[k] / samples[k].v).min(1.0);
    // λ_k = Ṽ_k / V_k; at rest, that of an adjacent moving sample.
    let lambda: Vec<f64> = (0..samples.len())
        .map(|k| {
            if moving(k) {
                return ratio(k);
            }
            let neighbours = [k.checked_sub(1), Some(k + 1).filter(|&j| j < samples.len())];
            neighbours
                .into_iter()
                .flatten()
                .filter(|&j| moving(j))
                .map(ratio)
                .fold(1.0, f64::min)
        })
        .collect();
    let g: Vec<f64> = lambda.iter().map(|l| 1.0 / l).collect();
    let mut tau = vec![0.0];
    for k in 0..g.len() - 1 {
        tau.push(tau[k] + 0.5 * dt * (g[k] + g[k + 1]));
    }
    let total = tau[tau.len() - 1];
    // Slowed far enough, the new timing would not fit in memory.
    super::trajectory::check_length(total, dt).map_err(ScalingError::Sampling)?;
    // The 1e-9 keeps an unchanged timing on its own grid despite rounding.
    let n = ((total / dt - 1e-9).ceil() as usize).max(1);
    let new_dt = total / n as f64;
    let flats: Vec<FlatSample> = (0..=n)
        .map(|j| {
            let target = if j == n { total } else { j as f64 * new_dt };
            let k = tau
                .partition_point(|&s| s <= target)
                .saturating_sub(1)
                .min(g.len() - 2);
            let slope = (g[k + 1] - g[k]) / dt;
            // τ_k + g_k h + slope h²/2 = target, in the form that is stable for any slope.
            let d = (target - tau[k]).max(0.0);
            let h = if j == n {
                dt
            } else {
                (2.0 * d / (g[k] + (g[k] * g[k] + 2.0 * slope * d).max(0.0).sqrt())).clamp(0.0, dt)
            };
            let f = samples[k].flat().lerp(&samples[k + 1].flat(), h / dt);
            let gt = g[k] + slope * h;
            let (l, l_dot) = (1.0 / gt, -slope / (gt * gt));
            FlatSample {
                x: f.x,
                y: f.y,
                vx: f.vx * l,
                vy: f.vy * l,
                ax: f.ax * l * l + f.vx * l_dot * l,
                ay: f.ay * l * l + f.vy * l_dot * l,
            }
        })
        .collect();
    Reference::from_samples(new_dt, &flats).map_err(ScalingError::Sampling)
}

fn check(limits: &Limits, o: &TimeScaling) -> Result<(), ScalingError> {
    if !(o.margin > 0.0 && o.margin <= 1.0) {
        return Err(ScalingError::BadMargin);
    }
    if !(limits.v_max > 0.0 && limits.omega_max > 0.0) {
        return Err(ScalingError::BadLimits);
    }
    if o.a_max.is_some_and(|a| a.is_nan() || a <= 0.0) {
        return Err(ScalingError::BadAcceleration);
    }
    if !(o.v_floor > 0.0 && o.v_floor < o.margin * limits.v_max) {
        return Err(ScalingError::BadFloor);
    }
    Ok(())
}

#[cfg(test)]
mod tests;
