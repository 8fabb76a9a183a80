//! The clearance sample: each robot's smallest clearance to another robot, over neighbour
//! lists that stand while robots move little, searched again through the grid otherwise.

use rapier2d::prelude::*;

use super::geometry::Pair;
use super::{Contacts, RESOLUTION};

/// How much farther than a robot's smallest clearance its neighbour list reaches (m): the lists
/// stand until two robots could together have moved this far since they were made.
const SKIN: f32 = 0.1;

/// Robot i's neighbours are `items[start[i]..start[i + 1]]`; `poses` is where every robot
/// was when the lists were made (empty: no lists).
#[derive(Default)]
pub(super) struct Neighbours {
    start: Vec<u32>,
    items: Vec<u32>,
    pub(super) poses: Vec<Pose>,
}

impl Neighbours {
    /// The farthest any point of any footprint has moved since the lists were made (+∞
    /// without lists, or when a pose is not finite: `f32::max` alone would drop a NaN).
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
            let moved = (now.translation - then.translation).length() + turn;
            if !moved.is_finite() {
                return f32::INFINITY;
            }
            far = far.max(moved);
        }
        far
    }
}

impl Contacts {
    /// Lowers each robot's smallest clearance by the distances at `self.poses`. Only pairs
    /// that could beat a robot's current smallest are measured: the grid bounds the search to
    /// the rows of cells within reach (each row one slice of robots), circumscribed circles
    /// and then the footprints' extents along the centre line prune it, and a robot at 0 is
    /// not searched at all.
    pub(in crate::world) fn sample_clearance(&mut self) {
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
