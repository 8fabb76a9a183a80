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

mod clearance;
mod events;
mod geometry;
mod grid;
mod touching;

use std::collections::BTreeMap;

use rapier2d::parry::shape::Cuboid;
use rapier2d::prelude::*;

use clearance::Neighbours;
use events::{EventCollector, PairEvent};
use grid::Grid;
pub(super) use touching::touches_now;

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
    /// Each robot's neighbours within its clearance plus [`clearance::SKIN`], as of the last search.
    neighbours: Neighbours,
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
}

#[cfg(test)]
mod tests;
