//! A uniform grid of the robots' centres for the clearance search.

use rapier2d::prelude::*;

use super::geometry::Pair;

/// A uniform grid of points, rebuilt each sample (a counting sort into cells).
#[derive(Default)]
pub(super) struct Grid {
    origin: Vector,
    cell: f32,
    nx: usize,
    ny: usize,
    /// Points of cell c: `order[starts[c]..starts[c + 1]]`, their positions and radii at the
    /// same places in `points` and `radii`.
    starts: Vec<u32>,
    pub(super) order: Vec<u32>,
    pub(super) points: Vec<Vector>,
    pub(super) radii: Vec<f32>,
    cell_of: Vec<u32>,
}

impl Grid {
    /// Cells at least `min_cell` wide, about one point per cell, at most ≈ 4 cells a point.
    pub(super) fn build(&mut self, poses: &[Pose], radius: &[f32], min_cell: f32) {
        let points = poses.iter().map(|p| p.translation);
        let (mut lo, mut hi) = (
            Vector::splat(f32::INFINITY),
            Vector::splat(f32::NEG_INFINITY),
        );
        let mut n = 0usize;
        for p in points.clone() {
            lo = lo.min(p);
            hi = hi.max(p);
            n += 1;
        }
        if !(lo.is_finite() && hi.is_finite()) {
            // No finite point (a broken body): one cell holds everything.
            lo = Vector::ZERO;
            hi = Vector::ZERO;
        }
        let size = (hi - lo).max(Vector::splat(1e-3));
        let mut cell = min_cell
            .max((size.x * size.y / n.max(1) as f32).sqrt())
            .max(1e-3);
        let dims = |cell: f32| {
            (
                ((size.x / cell) as usize).saturating_add(1),
                ((size.y / cell) as usize).saturating_add(1),
            )
        };
        let (mut nx, mut ny) = dims(cell);
        while nx.saturating_mul(ny) > 4 * n + 64 {
            cell *= 2.0;
            (nx, ny) = dims(cell);
        }
        self.origin = lo;
        self.cell = cell;
        self.nx = nx;
        self.ny = ny;
        let cells = nx * ny;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        for p in points.clone() {
            let (x, y) = self.coords(p);
            let c = y * nx + x;
            self.cell_of.push(c as u32);
            self.starts[c + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.order.clear();
        self.order.resize(n, 0);
        let mut fill = self.starts.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.order[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        self.points.clear();
        self.points
            .extend(self.order.iter().map(|&i| poses[i as usize].translation));
        self.radii.clear();
        self.radii
            .extend(self.order.iter().map(|&i| radius[i as usize]));
    }

    /// The cell holding `p` (clamped into the grid; a non-finite coordinate goes to 0).
    fn coords(&self, p: Vector) -> (usize, usize) {
        let at = |v: f32, o: f32, n: usize| (((v - o) / self.cell) as usize).min(n - 1);
        (
            at(p.x, self.origin.x, self.nx),
            at(p.y, self.origin.y, self.ny),
        )
    }

    fn cell(&self, x: usize, y: usize) -> &[u32] {
        let c = y * self.nx + x;
        &self.order[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// The exact clearance from robot `i` to the robots of the nearest ring of cells around
    /// it that holds another (+∞ when it is alone).
    pub(super) fn seed(&self, i: usize, pair: &Pair<'_>) -> f32 {
        let (cx, cy) = self.coords(pair.poses[i].translation);
        let mut best = f32::INFINITY;
        for k in 0..=self.nx.max(self.ny) {
            for (x, y) in self.ring(cx, cy, k) {
                for &j in self.cell(x, y) {
                    if j as usize != i {
                        best = best.min(pair.distance(i, j as usize));
                    }
                }
            }
            if best.is_finite() || self.covers(cx, cy, k) {
                break;
            }
        }
        best
    }

    /// The robots of the cells that overlap the square of half-width `reach` around `p`, one
    /// range of cell order per row of cells.
    pub(super) fn rows_within(
        &self,
        p: Vector,
        reach: f32,
    ) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let span = |v: f32, o: f32, n: usize| {
            let lo = ((v - reach - o) / self.cell).floor().max(0.0) as usize;
            let hi = (((v + reach - o) / self.cell).floor().max(0.0) as usize).min(n - 1);
            (lo.min(n - 1), hi)
        };
        let (x0, x1) = span(p.x, self.origin.x, self.nx);
        let (y0, y1) = span(p.y, self.origin.y, self.ny);
        (y0..=y1).map(move |y| {
            let (a, b) = (y * self.nx + x0, y * self.nx + x1 + 1);
            self.starts[a] as usize..self.starts[b] as usize
        })
    }

    /// The cells at Chebyshev distance exactly `k` from (cx, cy), inside the grid.
    fn ring(&self, cx: usize, cy: usize, k: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (cx, cy, k) = (cx as i64, cy as i64, k as i64);
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let rows = (cy - k..=cy + k).flat_map(move |y| {
            let edge = y == cy - k || y == cy + k;
            let step = if edge || k == 0 { 1 } else { 2 * k as usize };
            (cx - k..=cx + k).step_by(step).map(move |x| (x, y))
        });
        rows.filter(move |&(x, y)| (0..nx).contains(&x) && (0..ny).contains(&y))
            .map(|(x, y)| (x as usize, y as usize))
    }

    /// Whether the square of cells within `k` of (cx, cy) holds the whole grid.
    fn covers(&self, cx: usize, cy: usize, k: usize) -> bool {
        cx <= k && cx + k + 1 >= self.nx && cy <= k && cy + k + 1 >= self.ny
    }
}
