//! Robot–robot contacts over a run: the contact starts, from rapier's collision events, and
//! each robot's smallest clearance to another robot, sampled each control tick through a
//! uniform grid of the robots' centres (not all pairs). Walls and obstacles are not counted.
//!
//! rapier starts a contact when two colliders come within its prediction distance (2 cm here)
//! or would close the gap within the step, and stops it when they part beyond. A start counts
//! as a collision once the two footprints actually touch (within [`TOUCH`]) during that
//! contact: a near miss inside the prediction distance is not a collision, and a pair that
//! stays in contact — pushing, or chattering by a millimetre — counts once.
//!
//! Nothing here feeds back into the physics: the event flags only make rapier report, and the
//! distances are read from the colliders after the step.

use std::sync::{Mutex, PoisonError};

use rapier2d::parry::query::details::distance_cuboid_cuboid;
use rapier2d::parry::shape::Cuboid;
use rapier2d::prelude::*;

/// Footprints this close (m) touch: rapier's resting contacts sit within a fraction of it.
pub const TOUCH: f32 = 1e-3;

/// A robot's collider carries its index + 1 in `user_data` (0: a wall or an obstacle).
pub(super) fn robot_tag(index: usize) -> u128 {
    index as u128 + 1
}

fn robot_of(colliders: &ColliderSet, h: ColliderHandle) -> Option<usize> {
    let tag = colliders.get(h)?.user_data;
    (tag != 0).then(|| (tag - 1) as usize)
}

/// A robot–robot contact that rapier started or stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PairEvent {
    started: bool,
    colliders: [ColliderHandle; 2],
    robots: [usize; 2],
}

impl PairEvent {
    fn same_pair(&self, other: &PairEvent) -> bool {
        let [a, b] = self.robots;
        other.robots == [a, b] || other.robots == [b, a]
    }
}

/// Takes the robot–robot contact events of a physics step as rapier reports them (it emits
/// them in a sorted order, serially, so the list does not depend on threads).
#[derive(Default)]
pub(super) struct EventCollector {
    events: Mutex<Vec<PairEvent>>,
}

impl EventHandler for EventCollector {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        colliders: &ColliderSet,
        event: CollisionEvent,
        _pair: Option<&ContactPair>,
    ) {
        let (started, h1, h2) = match event {
            CollisionEvent::Started(h1, h2, _) => (true, h1, h2),
            CollisionEvent::Stopped(h1, h2, _) => (false, h1, h2),
        };
        if let (Some(a), Some(b)) = (robot_of(colliders, h1), robot_of(colliders, h2)) {
            self.events
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push(PairEvent {
                    started,
                    colliders: [h1, h2],
                    robots: [a, b],
                });
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// The run's contact log: starts per robot and in all, and the smallest clearances.
pub struct Contacts {
    pub(super) collector: EventCollector,
    /// Contacts rapier has started whose footprints have not touched yet.
    near: Vec<PairEvent>,
    collisions: Vec<u64>,
    total: u64,
    /// Smallest clearance to another robot so far (m; +∞ before the first sample).
    clearance: Vec<f32>,
    shapes: Vec<Cuboid>,
    /// Each footprint's circumscribed radius, and the largest.
    radius: Vec<f32>,
    max_radius: f32,
    /// This tick's poses, filled by the world before [`Contacts::sample_clearance`].
    pub(super) poses: Vec<Pose>,
    grid: Grid,
}

impl Contacts {
    /// A log for robots with these footprints (full width and length, m).
    pub fn new(footprints: impl IntoIterator<Item = [f32; 2]>) -> Self {
        let shapes: Vec<Cuboid> = footprints
            .into_iter()
            .map(|[l, w]| Cuboid::new(Vector::new(l / 2.0, w / 2.0)))
            .collect();
        let radius: Vec<f32> = shapes.iter().map(|c| c.half_extents.length()).collect();
        let n = shapes.len();
        Self {
            collector: EventCollector::default(),
            near: Vec::new(),
            collisions: vec![0; n],
            total: 0,
            clearance: vec![f32::INFINITY; n],
            max_radius: radius.iter().copied().fold(0.0, f32::max),
            radius,
            shapes,
            poses: Vec::with_capacity(n),
            grid: Grid::default(),
        }
    }

    /// Takes the contacts the last physics step started and stopped, and counts those whose
    /// footprints touch now. A robot that touched another has a clearance of 0 from then on,
    /// even if the contact ended before the next sample.
    pub(super) fn take_events(&mut self, colliders: &ColliderSet) {
        let events = self
            .collector
            .events
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner);
        for e in events.drain(..) {
            if e.started {
                self.near.push(e);
            } else {
                self.near.retain(|n| !n.same_pair(&e));
            }
        }
        let Self {
            near,
            shapes,
            collisions,
            clearance,
            total,
            ..
        } = self;
        near.retain(|n| {
            let [h1, h2] = n.colliders;
            let [a, b] = n.robots;
            let (Some(c1), Some(c2)) = (colliders.get(h1), colliders.get(h2)) else {
                return false;
            };
            let pos12 = c1.position().inv_mul(c2.position());
            if distance_cuboid_cuboid(&pos12, &shapes[a], &shapes[b]) > TOUCH {
                return true;
            }
            *total += 1;
            for i in [a, b] {
                collisions[i] += 1;
                clearance[i] = 0.0;
            }
            false
        });
    }

    /// Robot–robot contact starts over the run.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The contact starts robot `i` took part in.
    pub fn collisions(&self, i: usize) -> u64 {
        self.collisions[i]
    }

    /// Robot `i`'s smallest clearance to another robot so far (m); `None` before any sample
    /// found another robot (a fleet of one).
    pub fn min_clearance(&self, i: usize) -> Option<f64> {
        let c = self.clearance[i];
        c.is_finite().then_some(c as f64)
    }

    /// Lowers each robot's smallest clearance by the distances at `self.poses`. Only pairs
    /// that could beat a robot's current smallest are measured: the grid bounds the search,
    /// circumscribed circles and then the footprints' extents along the centre line prune it,
    /// and a robot at 0 is not searched at all.
    pub(super) fn sample_clearance(&mut self) {
        let n = self.poses.len();
        if n < 2 || n != self.shapes.len() {
            return;
        }
        let Self {
            clearance,
            shapes,
            radius,
            max_radius,
            poses,
            grid,
            ..
        } = self;
        grid.build(poses.iter().map(|p| p.translation), 2.0 * *max_radius);
        for i in 0..n {
            if clearance[i] <= 0.0 {
                continue;
            }
            let p = poses[i].translation;
            let reach = radius[i] + *max_radius;
            let mut best = clearance[i];
            let (cx, cy) = grid.coords(p);
            for k in 0..=grid.nx.max(grid.ny) {
                // Every robot not yet seen lies outside the square of cells within k − 1.
                if k > 0 && grid.gap_outside(p, cx, cy, k - 1) - reach >= best {
                    break;
                }
                for (gx, gy) in grid.ring(cx, cy, k) {
                    if grid.cell_distance(p, gx, gy) - reach >= best {
                        continue;
                    }
                    for &j in grid.cell(gx, gy) {
                        let j = j as usize;
                        if j == i {
                            continue;
                        }
                        let d = poses[j].translation - p;
                        let dist = d.length();
                        if dist - radius[i] - radius[j] >= best {
                            continue;
                        }
                        if dist > 0.0 {
                            let u = d / dist;
                            let along = extent_along(&shapes[i], &poses[i], u)
                                + extent_along(&shapes[j], &poses[j], u);
                            if dist - along >= best {
                                continue;
                            }
                        }
                        let pos12 = poses[i].inv_mul(&poses[j]);
                        let exact = distance_cuboid_cuboid(&pos12, &shapes[i], &shapes[j]);
                        best = best.min(exact);
                        clearance[j] = clearance[j].min(exact);
                    }
                }
                if grid.covers(cx, cy, k) {
                    break;
                }
            }
            clearance[i] = best;
        }
    }
}

/// Half the footprint's extent along the unit vector `u` (its support distance).
fn extent_along(shape: &Cuboid, pose: &Pose, u: Vector) -> f32 {
    let local = pose.rotation.inverse_transform_vector(u);
    shape.half_extents.x * local.x.abs() + shape.half_extents.y * local.y.abs()
}

/// A uniform grid of points, rebuilt each sample (a counting sort into cells).
#[derive(Default)]
struct Grid {
    origin: Vector,
    cell: f32,
    nx: usize,
    ny: usize,
    /// Points of cell c: `order[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    order: Vec<u32>,
    cell_of: Vec<u32>,
}

impl Grid {
    /// Cells at least `min_cell` wide, about one point per cell, at most ≈ 4 cells a point.
    fn build(&mut self, points: impl Iterator<Item = Vector> + Clone, min_cell: f32) {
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

    /// How far `p` is from leaving the square of cells within `k` of (cx, cy).
    fn gap_outside(&self, p: Vector, cx: usize, cy: usize, k: usize) -> f32 {
        let (k, h) = (k as f32, self.cell);
        let x_lo = self.origin.x + (cx as f32 - k) * h;
        let x_hi = self.origin.x + (cx as f32 + k + 1.0) * h;
        let y_lo = self.origin.y + (cy as f32 - k) * h;
        let y_hi = self.origin.y + (cy as f32 + k + 1.0) * h;
        (p.x - x_lo).min(x_hi - p.x).min(p.y - y_lo).min(y_hi - p.y)
    }

    /// Whether the square of cells within `k` of (cx, cy) holds the whole grid.
    fn covers(&self, cx: usize, cy: usize, k: usize) -> bool {
        cx <= k && cx + k + 1 >= self.nx && cy <= k && cy + k + 1 >= self.ny
    }

    /// Distance from `p` to cell (x, y) (0 inside it).
    fn cell_distance(&self, p: Vector, x: usize, y: usize) -> f32 {
        let lo = self.origin + Vector::new(x as f32, y as f32) * self.cell;
        let hi = lo + Vector::splat(self.cell);
        let d = (lo - p).max(p - hi).max(Vector::ZERO);
        d.length()
    }
}

#[cfg(test)]
mod tests;
