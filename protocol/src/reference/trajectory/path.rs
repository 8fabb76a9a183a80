//! Geometry of a path: the polyline through a list of points, parameterised by arc length s.

use nalgebra::Point2;

use super::SamplingError;

/// A polyline with its cumulative arc lengths: s_0 = 0, s_{i+1} = s_i + |p_{i+1} − p_i|.
/// Repeated points (zero-length segments) are allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    points: Vec<Point2<f64>>,
    arc: Vec<f64>,
}

/// The point of a path nearest to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Euclidean distance from the query point (m).
    pub distance: f64,
    /// The nearest point itself.
    pub point: Point2<f64>,
    /// Index of its segment (points[segment] → points[segment + 1]); 0 for a one-point path.
    pub segment: usize,
    /// Position along that segment, in [0, 1].
    pub fraction: f64,
    /// Its arc length from the start of the path (m).
    pub arc_length: f64,
}

impl Path {
    /// The polyline through `points`; at least one, all finite.
    pub fn try_new(points: Vec<Point2<f64>>) -> Result<Self, SamplingError> {
        if points.is_empty() {
            return Err(SamplingError::Empty);
        }
        if let Some(index) = points
            .iter()
            .position(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(SamplingError::NonFinite { index });
        }
        Ok(Self::new(points))
    }

    /// As [`Path::try_new`], for points already checked.
    pub(super) fn new(points: Vec<Point2<f64>>) -> Self {
        let mut arc = Vec::with_capacity(points.len());
        let mut s = 0.0;
        arc.push(s);
        for w in points.windows(2) {
            s += (w[1] - w[0]).norm();
            arc.push(s);
        }
        Path { points, arc }
    }

    /// This path with its points at least `spacing` apart (the first and the last kept): the
    /// same curve to within its chords' error, with fewer segments to search.
    pub fn thinned(&self, spacing: f64) -> Path {
        let points = &self.points;
        if points.len() <= 2 {
            return self.clone();
        }
        let mut kept = vec![points[0]];
        for p in &points[1..points.len() - 1] {
            if (p - kept[kept.len() - 1]).norm() >= spacing {
                kept.push(*p);
            }
        }
        kept.push(points[points.len() - 1]);
        Path::new(kept)
    }

    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Cumulative arc length at each point.
    pub fn arc_lengths(&self) -> &[f64] {
        &self.arc
    }

    /// Total length (m).
    pub fn length(&self) -> f64 {
        self.arc[self.arc.len() - 1]
    }

    /// The point at arc length `s`, clamped to [0, length].
    pub fn point_at(&self, s: f64) -> Point2<f64> {
        let (i, f) = self.segment_at(s);
        self.on_segment(i, f)
    }

    /// (segment, fraction) of arc length `s`, clamped to [0, length].
    pub fn segment_at(&self, s: f64) -> (usize, f64) {
        let n = self.points.len();
        if n == 1 || s.is_nan() || s <= 0.0 {
            return (0, 0.0);
        }
        if s >= self.length() {
            return (n - 2, 1.0);
        }
        // First i with arc[i + 1] > s.
        let i = self
            .arc
            .partition_point(|&a| a <= s)
            .saturating_sub(1)
            .min(n - 2);
        (i, self.fraction(i, s))
    }

    /// As [`Path::segment_at`], searching forward from segment `hint` (which is then the
    /// result's): the same answer, in a few steps when `s` grows slowly from call to call, as
    /// a progress does (a cold path's binary search costs a cache miss per step).
    pub fn segment_at_from(&self, s: f64, hint: &mut usize) -> (usize, f64) {
        let n = self.points.len();
        if n == 1 || s.is_nan() || s <= 0.0 || s >= self.length() || self.arc[*hint] > s {
            let found = self.segment_at(s);
            *hint = found.0;
            return found;
        }
        let mut i = *hint;
        while i + 1 < n && self.arc[i + 1] <= s {
            i += 1;
        }
        let i = i.min(n - 2);
        *hint = i;
        (i, self.fraction(i, s))
    }

    /// Where arc length `s` lies on segment `i`, in [0, 1] (0 on a zero-length segment).
    fn fraction(&self, i: usize, s: f64) -> f64 {
        let len = self.arc[i + 1] - self.arc[i];
        if len > 0.0 {
            ((s - self.arc[i]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    fn on_segment(&self, i: usize, f: f64) -> Point2<f64> {
        if self.points.len() == 1 {
            return self.points[0];
        }
        self.points[i] + (self.points[i + 1] - self.points[i]) * f
    }

    /// The nearest point of the whole path to `p`.
    pub fn nearest(&self, p: Point2<f64>) -> Nearest {
        self.nearest_between(p, 0.0, f64::INFINITY)
    }

    /// The nearest point to `p` among those with arc length in [s_from, s_to] (clamped to the
    /// path; s_to < s_from means the single point at s_from). Ties go to the smaller s.
    pub fn nearest_between(&self, p: Point2<f64>, s_from: f64, s_to: f64) -> Nearest {
        let s_from = s_from.clamp(0.0, self.length());
        let s_to = s_to.clamp(s_from, self.length());
        self.nearest_in(p, s_from, s_to, self.segment_at(s_from))
    }

    /// As [`Path::nearest_between`], the segment of `s_from` searched forward from `hint`
    /// ([`Path::segment_at_from`]): for a caller whose `s_from` never decreases.
    pub fn nearest_between_from(
        &self,
        p: Point2<f64>,
        s_from: f64,
        s_to: f64,
        hint: &mut usize,
    ) -> Nearest {
        let s_from = s_from.clamp(0.0, self.length());
        let s_to = s_to.clamp(s_from, self.length());
        let start = self.segment_at_from(s_from, hint);
        self.nearest_in(p, s_from, s_to, start)
    }

    /// The nearest point to `p` in [s_from, s_to] (clamped already), from `s_from`'s segment
    /// and fraction on.
    fn nearest_in(
        &self,
        p: Point2<f64>,
        s_from: f64,
        s_to: f64,
        (first, f_from): (usize, f64),
    ) -> Nearest {
        let start = self.on_segment(first, f_from);
        let mut best = Nearest {
            distance: (p - start).norm(),
            point: start,
            segment: first,
            fraction: f_from,
            arc_length: s_from,
        };
        for i in first..self.points.len().saturating_sub(1) {
            if self.arc[i] > s_to {
                break;
            }
            let (a, b) = (self.points[i], self.points[i + 1]);
            let len = self.arc[i + 1] - self.arc[i];
            if len <= 0.0 {
                continue;
            }
            let lo = ((s_from - self.arc[i]) / len).max(0.0);
            let hi = ((s_to - self.arc[i]) / len).min(1.0);
            let f = ((p - a).dot(&(b - a)) / (len * len)).clamp(lo, hi);
            let q = a + (b - a) * f;
            let d = (p - q).norm();
            if d < best.distance {
                best = Nearest {
                    distance: d,
                    point: q,
                    segment: i,
                    fraction: f,
                    arc_length: self.arc[i] + f * len,
                };
            }
        }
        best
    }
}
