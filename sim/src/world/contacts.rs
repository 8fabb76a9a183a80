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

use std::collections::BTreeMap;
use std::sync::{Mutex, PoisonError};

use rapier2d::parry::query::details::distance_cuboid_cuboid;
use rapier2d::parry::shape::Cuboid;
use rapier2d::prelude::*;

/// Footprints this close (m) touch: rapier's resting contacts sit within a fraction of it.
pub const TOUCH: f32 = 1e-3;

/// Clearances are resolved to this (m): a pair is measured only if it could come closer than a
/// robot's smallest clearance so far by more, so a smallest clearance may stand up to this much
/// above the true one (robots driving in parallel lanes are not measured again every tick).
pub const RESOLUTION: f32 = 1e-4;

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
    /// The pair's robots, lower index first.
    fn key(&self) -> (usize, usize) {
        let [a, b] = self.robots;
        (a.min(b), a.max(b))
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
    /// Contacts rapier has started whose footprints have not touched yet, by robot pair.
    near: BTreeMap<(usize, usize), PairEvent>,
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
    /// Each robot's neighbours within its clearance plus [`SKIN`], as of the last search.
    neighbours: Neighbours,
}

/// How much farther than a robot's smallest clearance its neighbour list reaches (m): the lists
/// stand until two robots could together have moved this far since they were made.
const SKIN: f32 = 0.1;

/// Robot i's neighbours are `items[start[i]..start[i + 1]]`; `poses` is where every robot
/// was when the lists were made (empty: no lists).
#[derive(Default)]
struct Neighbours {
    start: Vec<u32>,
    items: Vec<u32>,
    poses: Vec<Pose>,
}

impl Neighbours {
    /// The farthest any point of any footprint has moved since the lists were made (+∞
    /// without lists).
    fn moved(&self, poses: &[Pose], radius: &[f32]) -> f32 {
        if self.poses.len() != poses.len() {
            return f32::INFINITY;
        }
        let mut far = 0.0f32;
        for ((now, then), r) in poses.iter().zip(&self.poses).zip(radius) {
            let (a, b) = (now.rotation, then.rotation);
            // The chord a point at r sweeps when turned by the angle between them.
            let cos = a.cos() * b.cos() + a.sin() * b.sin();
            let turn = r * (2.0 * (1.0 - cos)).max(0.0).sqrt();
            far = far.max((now.translation - then.translation).length() + turn);
        }
        if far.is_finite() {
            far
        } else {
            f32::INFINITY
        }
    }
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
            near: BTreeMap::new(),
            collisions: vec![0; n],
            total: 0,
            clearance: vec![f32::INFINITY; n],
            max_radius: radius.iter().copied().fold(0.0, f32::max),
            radius,
            shapes,
            poses: Vec::with_capacity(n),
            grid: Grid::default(),
            neighbours: Neighbours::default(),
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
                self.near.insert(e.key(), e);
            } else {
                self.near.remove(&e.key());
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
        near.retain(|_, n| {
            let [h1, h2] = n.colliders;
            let [a, b] = n.robots;
            let (Some(c1), Some(c2)) = (colliders.get(h1), colliders.get(h2)) else {
                return false;
            };
            let (pa, pb) = (c1.position(), c2.position());
            // The edge-normal separation first: most near contacts are plainly apart.
            let d = pb.translation - pa.translation;
            if separation(&shapes[a], pa, &shapes[b], pb, d) > TOUCH
                || distance_cuboid_cuboid(&pa.inv_mul(pb), &shapes[a], &shapes[b]) > TOUCH
            {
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
    /// that could beat a robot's current smallest are measured: the grid bounds the search to
    /// the rows of cells within reach (each row one slice of robots), circumscribed circles
    /// and then the footprints' extents along the centre line prune it, and a robot at 0 is
    /// not searched at all.
    pub(super) fn sample_clearance(&mut self) {
        let n = self.poses.len();
        if n < 2 || n != self.shapes.len() {
            return;
        }
        if 2.0 * self.neighbours.moved(&self.poses, &self.radius) <= SKIN {
            self.sample_neighbours();
        } else {
            self.search();
        }
    }

    /// The sample over the neighbour lists: a robot that was not on robot i's list was at
    /// least its clearance plus [`SKIN`] away, and the two have not moved that much since.
    fn sample_neighbours(&mut self) {
        let Self {
            clearance,
            shapes,
            radius,
            poses,
            neighbours,
            ..
        } = self;
        let pair = Pair {
            shapes,
            poses,
            radius,
        };
        for i in 0..poses.len() {
            if clearance[i] <= 0.0 {
                continue;
            }
            let mut best = clearance[i];
            let list = neighbours.start[i] as usize..neighbours.start[i + 1] as usize;
            for &j in &neighbours.items[list] {
                let j = j as usize;
                if let Some(exact) = pair.closer_than(i, j, best - RESOLUTION) {
                    best = best.min(exact);
                    clearance[j] = clearance[j].min(exact);
                }
            }
            clearance[i] = best;
        }
    }

    /// The sample through the grid, making the neighbour lists on the way.
    fn search(&mut self) {
        let n = self.poses.len();
        let Self {
            clearance,
            shapes,
            radius,
            max_radius,
            poses,
            grid,
            neighbours,
            ..
        } = self;
        grid.build(poses, radius, 2.0 * *max_radius);
        let pair = Pair {
            shapes,
            poses,
            radius,
        };
        neighbours.start.clear();
        neighbours.items.clear();
        neighbours.poses.clear();
        neighbours.poses.extend_from_slice(poses);
        for i in 0..n {
            neighbours.start.push(neighbours.items.len() as u32);
            if clearance[i] <= 0.0 {
                continue;
            }
            let mut best = clearance[i];
            if !best.is_finite() {
                // The first sample: the nearest ring of cells with another robot gives a
                // clearance to beat.
                best = grid.seed(i, &pair);
                if !best.is_finite() {
                    continue;
                }
            }
            let p = poses[i].translation;
            let reach = best + SKIN + radius[i] + *max_radius;
            for row in grid.rows_within(p, reach) {
                // The circles first, over the row's robots in cell order (contiguous).
                for k in row {
                    let limit = best - RESOLUTION;
                    let circles = limit + SKIN + radius[i] + grid.radii[k];
                    let d = grid.points[k] - p;
                    if circles <= 0.0 || d.length_squared() >= circles * circles {
                        continue;
                    }
                    let j = grid.order[k] as usize;
                    if j == i {
                        continue;
                    }
                    neighbours.items.push(j as u32);
                    if let Some(exact) = pair.closer_than(i, j, limit) {
                        best = best.min(exact);
                        clearance[j] = clearance[j].min(exact);
                    }
                }
            }
            clearance[i] = best;
        }
        neighbours.start.push(neighbours.items.len() as u32);
    }
}

/// The footprints and this sample's poses, to measure pairs.
struct Pair<'a> {
    shapes: &'a [Cuboid],
    poses: &'a [Pose],
    radius: &'a [f32],
}

impl Pair<'_> {
    /// The distance between footprints `i` and `j`, measured exactly only if the cheap bounds
    /// (circumscribed circles, then the separation along the four edge normals) leave it
    /// below `limit`.
    #[inline]
    fn closer_than(&self, i: usize, j: usize, limit: f32) -> Option<f32> {
        let d = self.poses[j].translation - self.poses[i].translation;
        let circles = limit + self.radius[i] + self.radius[j];
        if circles <= 0.0 || d.length_squared() >= circles * circles {
            return None;
        }
        self.below(i, j, d, limit)
    }

    /// The distance between footprints `i` and `j` (`d`: centre to centre) if the separation
    /// along their edge normals leaves it below `limit`.
    #[inline]
    fn below(&self, i: usize, j: usize, d: Vector, limit: f32) -> Option<f32> {
        let (a, b) = (&self.shapes[i], &self.shapes[j]);
        let (pa, pb) = (&self.poses[i], &self.poses[j]);
        let gap = separation(a, pa, b, pb, d);
        if gap >= limit {
            return None;
        }
        if gap <= 0.0 {
            // No separating edge normal: the footprints overlap or touch.
            return Some(0.0);
        }
        // Apart: the nearest points of two convex polygons include a corner of one of them.
        let mut nearest = f32::INFINITY;
        for c in corners(b, pb) {
            nearest = nearest.min(to_box(a, pa, c));
        }
        for c in corners(a, pa) {
            nearest = nearest.min(to_box(b, pb, c));
        }
        Some(nearest)
    }

    fn distance(&self, i: usize, j: usize) -> f32 {
        self.closer_than(i, j, f32::INFINITY)
            .unwrap_or(f32::INFINITY)
    }
}

/// The four corners of a footprint at `pose`.
#[inline]
fn corners(shape: &Cuboid, pose: &Pose) -> [Vector; 4] {
    let (r, h, c) = (pose.rotation, shape.half_extents, pose.translation);
    let (u, v) = (
        Vector::new(r.cos(), r.sin()) * h.x,
        Vector::new(-r.sin(), r.cos()) * h.y,
    );
    [c + u + v, c + u - v, c - u + v, c - u - v]
}

/// Distance from point `p` to a footprint at `pose` (0 inside it).
#[inline]
fn to_box(shape: &Cuboid, pose: &Pose, p: Vector) -> f32 {
    let q = pose.rotation.inverse_transform_vector(p - pose.translation);
    (q.abs() - shape.half_extents).max(Vector::ZERO).length()
}

/// A lower bound of the distance between two footprints (`d`: from A's centre to B's): each
/// box against the other's bounding box in its frame. 0 exactly when no edge normal separates
/// them (they overlap or touch); the distance itself when they are parallel, or when the nearest
/// points are a corner and an edge.
#[inline]
fn separation(a: &Cuboid, pa: &Pose, b: &Cuboid, pb: &Pose, d: Vector) -> f32 {
    let (ra, rb) = (pa.rotation, pb.rotation);
    let (a1, a2) = (
        Vector::new(ra.cos(), ra.sin()),
        Vector::new(-ra.sin(), ra.cos()),
    );
    let (b1, b2) = (
        Vector::new(rb.cos(), rb.sin()),
        Vector::new(-rb.sin(), rb.cos()),
    );
    let (ha, hb) = (a.half_extents, b.half_extents);
    // |cos| between the axes: the projections of one box's half extents on the other's axes.
    let (c11, c12) = (a1.dot(b1).abs(), a1.dot(b2).abs());
    let (c21, c22) = (a2.dot(b1).abs(), a2.dot(b2).abs());
    let on_a1 = d.dot(a1).abs() - ha.x - hb.x * c11 - hb.y * c12;
    let on_a2 = d.dot(a2).abs() - ha.y - hb.x * c21 - hb.y * c22;
    let on_b1 = d.dot(b1).abs() - hb.x - ha.x * c11 - ha.y * c21;
    let on_b2 = d.dot(b2).abs() - hb.y - ha.x * c12 - ha.y * c22;
    // Each box against the other's bounding box in its own frame (which holds the other).
    let in_a = Vector::new(on_a1, on_a2).max(Vector::ZERO).length();
    let in_b = Vector::new(on_b1, on_b2).max(Vector::ZERO).length();
    in_a.max(in_b)
}

/// A uniform grid of points, rebuilt each sample (a counting sort into cells).
#[derive(Default)]
struct Grid {
    origin: Vector,
    cell: f32,
    nx: usize,
    ny: usize,
    /// Points of cell c: `order[starts[c]..starts[c + 1]]`, their positions and radii at the
    /// same places in `points` and `radii`.
    starts: Vec<u32>,
    order: Vec<u32>,
    points: Vec<Vector>,
    radii: Vec<f32>,
    cell_of: Vec<u32>,
}

impl Grid {
    /// Cells at least `min_cell` wide, about one point per cell, at most ≈ 4 cells a point.
    fn build(&mut self, poses: &[Pose], radius: &[f32], min_cell: f32) {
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
    fn seed(&self, i: usize, pair: &Pair<'_>) -> f32 {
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
    fn rows_within(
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

#[cfg(test)]
mod tests;
