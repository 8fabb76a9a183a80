//! Reference trajectories of the unicycle as its flat outputs (`docs/PROTOCOL.md`, "The task's
//! reference"; `docs/CONTROL.md`, differential flatness).
//!
//! The flat outputs z = (x, y) and their first two derivatives determine the rest:
//! θ = atan2(ẏ, ẋ), V = √(ẋ² + ẏ²) (taken ≥ 0: a reference drives forward), and
//! ω = (ẋ ÿ − ẏ ẍ)/(ẋ² + ẏ²). Where V < [`SPEED_EPS`] the heading is undefined: θ is carried
//! over from the nearest sample that moves (a reference at rest keeps the heading it arrives
//! with, or starts with the heading it leaves with) and ω is set to 0. No NaN, ever.
//!
//! A [`Reference`] holds samples on a uniform time grid, t_k = k·dt, the last one exactly at
//! the duration. Its geometry is a [`Path`]: the polyline through the sampled positions.

use std::fmt;

use nalgebra::{Point2, Vector2};

use crate::angle::wrap;
use crate::scenario::Pose;

mod path;
pub use path::{Nearest, Path};

/// Below this speed (m/s) the heading of the flat outputs is undefined.
pub const SPEED_EPS: f64 = 1e-9;

/// Flat outputs and their first two time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatSample {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub ax: f64,
    pub ay: f64,
}

impl FlatSample {
    /// The flat outputs at time `t` of a counter-clockwise circle of radius `r` about the
    /// origin at angular rate `w` (rad/s), from (r, 0) at t = 0.
    pub fn on_circle(r: f64, w: f64, t: f64) -> Self {
        let (s, c) = (w * t).sin_cos();
        FlatSample {
            x: r * c,
            y: r * s,
            vx: -r * w * s,
            vy: r * w * c,
            ax: -r * w * w * c,
            ay: -r * w * w * s,
        }
    }

    fn is_finite(&self) -> bool {
        [self.x, self.y, self.vx, self.vy, self.ax, self.ay]
            .iter()
            .all(|v| v.is_finite())
    }

    /// Linear interpolation: `self` at f = 0, `other` at f = 1.
    pub fn lerp(&self, other: &Self, f: f64) -> Self {
        let l = |a: f64, b: f64| a + (b - a) * f;
        FlatSample {
            x: l(self.x, other.x),
            y: l(self.y, other.y),
            vx: l(self.vx, other.vx),
            vy: l(self.vy, other.vy),
            ax: l(self.ax, other.ax),
            ay: l(self.ay, other.ay),
        }
    }
}

/// What the flat outputs imply: (θ if defined, V ≥ 0, ω). ω = 0 where θ is undefined.
pub fn derived(f: &FlatSample) -> (Option<f64>, f64, f64) {
    let speed_sq = f.vx * f.vx + f.vy * f.vy;
    let speed = speed_sq.sqrt();
    if speed < SPEED_EPS {
        return (None, speed, 0.0);
    }
    let omega = (f.vx * f.ay - f.vy * f.ax) / speed_sq;
    (Some(f.vy.atan2(f.vx)), speed, omega)
}

/// One sample of a reference: time, flat outputs with derivatives, and the derived θ, V, ω.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefPoint {
    /// Time since the start of the reference (s).
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub ax: f64,
    pub ay: f64,
    pub theta: f64,
    /// Speed, ≥ 0.
    pub v: f64,
    pub omega: f64,
}

impl RefPoint {
    fn new(t: f64, f: &FlatSample, theta: f64, v: f64, omega: f64) -> Self {
        let FlatSample {
            x,
            y,
            vx,
            vy,
            ax,
            ay,
        } = *f;
        RefPoint {
            t,
            x,
            y,
            vx,
            vy,
            ax,
            ay,
            theta,
            v,
            omega,
        }
    }

    pub fn flat(&self) -> FlatSample {
        FlatSample {
            x: self.x,
            y: self.y,
            vx: self.vx,
            vy: self.vy,
            ax: self.ax,
            ay: self.ay,
        }
    }

    pub fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }

    pub fn velocity(&self) -> Vector2<f64> {
        Vector2::new(self.vx, self.vy)
    }

    pub fn pose(&self) -> Pose {
        Pose::new(self.x, self.y, self.theta)
    }

    /// This point held at rest at time `t`: velocity, acceleration, V and ω zero, the pose kept.
    pub fn at_rest(self, t: f64) -> RefPoint {
        RefPoint {
            t,
            vx: 0.0,
            vy: 0.0,
            ax: 0.0,
            ay: 0.0,
            v: 0.0,
            omega: 0.0,
            ..self
        }
    }
}

/// Why a reference could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SamplingError {
    /// The time step is not a positive finite number.
    BadTimeStep,
    /// The duration is not a positive finite number.
    BadDuration,
    /// No samples.
    Empty,
    /// Sample `index` has a non-finite value.
    NonFinite { index: usize },
    /// The reference would need more than [`MAX_SAMPLES`] samples (`duration` s at `dt`).
    TooLong { duration: f64, dt: f64 },
}

/// The most samples one reference may hold: an hour at 50 Hz is 180,000 (≈ 20 MB a robot).
/// More is refused rather than allocated (a trajectory of 1e7 s, or a path at 1e-9 m/s, asked
/// for gigabytes).
pub const MAX_SAMPLES: usize = 250_000;

impl fmt::Display for SamplingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadTimeStep => write!(f, "the time step must be positive and finite"),
            Self::BadDuration => write!(f, "the duration must be positive and finite"),
            Self::Empty => write!(f, "a reference needs at least one sample"),
            Self::NonFinite { index } => write!(f, "sample {index} is not finite"),
            Self::TooLong { duration, dt } => write!(
                f,
                "the reference would last {duration:.6e} s, more than {MAX_SAMPLES} samples of \
                 {dt} s (at 50 Hz: {:.0} s); shorten the task or raise its speed",
                MAX_SAMPLES as f64 * 0.02
            ),
        }
    }
}

impl std::error::Error for SamplingError {}

/// Samples of flat outputs on a uniform time grid, with the derived θ, V, ω.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    dt: f64,
    samples: Vec<RefPoint>,
    path: Path,
}

impl Reference {
    /// Builds a reference from samples at t_k = k·dt.
    pub fn from_samples(dt: f64, flats: &[FlatSample]) -> Result<Self, SamplingError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SamplingError::BadTimeStep);
        }
        if flats.is_empty() {
            return Err(SamplingError::Empty);
        }
        if let Some(index) = flats.iter().position(|f| !f.is_finite()) {
            return Err(SamplingError::NonFinite { index });
        }
        let derived: Vec<_> = flats.iter().map(derived).collect();
        let headings = fill_headings(derived.iter().map(|d| d.0));
        let samples: Vec<RefPoint> = flats
            .iter()
            .zip(&derived)
            .zip(headings)
            .enumerate()
            .map(|(k, ((f, &(_, v, omega)), theta))| {
                RefPoint::new(k as f64 * dt, f, theta, v, omega)
            })
            .collect();
        let path = Path::new(samples.iter().map(RefPoint::position).collect());
        Ok(Reference { dt, samples, path })
    }

    /// Samples `flat(t)` on [0, duration] with a step of at most `max_dt`: the step is shortened
    /// to duration / ⌈duration / max_dt⌉ so that the last sample is exactly at the duration.
    pub fn from_fn(
        duration: f64,
        max_dt: f64,
        mut flat: impl FnMut(f64) -> FlatSample,
    ) -> Result<Self, SamplingError> {
        let (n, dt) = grid(duration, max_dt)?;
        let flats: Vec<FlatSample> = (0..=n)
            .map(|k| flat(if k == n { duration } else { k as f64 * dt }))
            .collect();
        Self::from_samples(dt, &flats)
    }

    /// Grid step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Time of the last sample (s).
    pub fn duration(&self) -> f64 {
        self.dt * (self.samples.len() - 1) as f64
    }

    /// The samples, at t_k = k·dt.
    pub fn samples(&self) -> &[RefPoint] {
        &self.samples
    }

    pub fn first(&self) -> &RefPoint {
        &self.samples[0]
    }

    pub fn last(&self) -> &RefPoint {
        &self.samples[self.samples.len() - 1]
    }

    /// The sampled positions (the geometry of the reference).
    pub fn points(&self) -> &[Point2<f64>] {
        self.path.points()
    }

    /// The polyline through the sampled positions.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Length of the polyline through the samples (m).
    pub fn length(&self) -> f64 {
        self.path.length()
    }

    /// The point of the polyline nearest to `p` (distance, segment, arc length).
    pub fn nearest(&self, p: Point2<f64>) -> Nearest {
        self.path.nearest(p)
    }

    /// The reference at time `t`: linear interpolation of the flat outputs and derivatives
    /// between the neighbouring grid points, with θ, V, ω derived again from the interpolated
    /// values (θ interpolated on the circle where V < [`SPEED_EPS`]).
    ///
    /// Before the start: the first sample as is. After the end: the final pose held at rest
    /// (velocity, acceleration, V and ω zero, θ kept), so that the reference stays consistent
    /// (a point that does not move has no velocity). `t` of the result is the requested time.
    pub fn sample(&self, t: f64) -> RefPoint {
        let last = self.samples.len() - 1;
        if t.is_nan() || t <= 0.0 || last == 0 {
            let p = self.samples[0];
            return if t > 0.0 && last == 0 {
                p.at_rest(t)
            } else {
                p
            };
        }
        if t >= self.duration() {
            return self.samples[last].at_rest(t);
        }
        let k = ((t / self.dt).floor() as usize).min(last - 1);
        let f = (t / self.dt - k as f64).clamp(0.0, 1.0);
        let (a, b) = (&self.samples[k], &self.samples[k + 1]);
        let flat = a.flat().lerp(&b.flat(), f);
        let (theta, v, omega) = derived(&flat);
        let theta = theta.unwrap_or_else(|| wrap(a.theta + f * wrap(b.theta - a.theta)));
        RefPoint::new(t, &flat, theta, v, omega)
    }
}

/// (intervals, step) of the uniform grid on [0, duration] with step ≤ max_dt.
pub(crate) fn grid(duration: f64, max_dt: f64) -> Result<(usize, f64), SamplingError> {
    if !(max_dt > 0.0 && max_dt.is_finite()) {
        return Err(SamplingError::BadTimeStep);
    }
    if !(duration > 0.0 && duration.is_finite()) {
        return Err(SamplingError::BadDuration);
    }
    check_length(duration, max_dt)?;
    let n = ((duration / max_dt).ceil() as usize).max(1);
    Ok((n, duration / n as f64))
}

/// A reference of `duration` s sampled every `dt` s must fit in [`MAX_SAMPLES`].
pub(crate) fn check_length(duration: f64, dt: f64) -> Result<(), SamplingError> {
    if duration / dt < MAX_SAMPLES as f64 {
        Ok(())
    } else {
        Err(SamplingError::TooLong { duration, dt })
    }
}

/// Fills undefined headings from the nearest defined one before (or, for a leading run, after);
/// 0 if none is defined.
fn fill_headings(headings: impl Iterator<Item = Option<f64>>) -> Vec<f64> {
    let headings: Vec<Option<f64>> = headings.collect();
    let first_defined = headings.iter().flatten().next().copied().unwrap_or(0.0);
    let mut carried = first_defined;
    headings
        .into_iter()
        .map(|h| {
            if let Some(h) = h {
                carried = h;
            }
            carried
        })
        .collect()
}

#[cfg(test)]
mod tests;
