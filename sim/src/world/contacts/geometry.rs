//! Box geometry: distances between two robots' footprints, with cheap bounds first.

use rapier2d::parry::query::details::distance_cuboid_cuboid;
use rapier2d::parry::shape::Cuboid;
use rapier2d::prelude::*;

use super::TOUCH;

/// Whether two footprints touch: within [`TOUCH`] of each other. The edge-normal separation
/// first: most pairs are plainly apart, or overlap.
pub(super) fn touch(a: &Cuboid, pa: &Pose, b: &Cuboid, pb: &Pose) -> bool {
    let gap = separation(a, pa, b, pb, pb.translation - pa.translation);
    gap <= 0.0 || (gap <= TOUCH && distance_cuboid_cuboid(&pa.inv_mul(pb), a, b) <= TOUCH)
}

/// The footprints and this sample's poses, to measure pairs.
pub(super) struct Pair<'a> {
    pub(super) shapes: &'a [Cuboid],
    pub(super) poses: &'a [Pose],
    pub(super) radius: &'a [f32],
}

impl Pair<'_> {
    /// The distance between footprints `i` and `j`, measured exactly only if the cheap bounds
    /// (circumscribed circles, then the separation along the four edge normals) leave it
    /// below `limit`.
    #[inline]
    pub(super) fn closer_than(&self, i: usize, j: usize, limit: f32) -> Option<f32> {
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

    pub(super) fn distance(&self, i: usize, j: usize) -> f32 {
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
pub(super) fn separation(a: &Cuboid, pa: &Pose, b: &Cuboid, pb: &Pose, d: Vector) -> f32 {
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
