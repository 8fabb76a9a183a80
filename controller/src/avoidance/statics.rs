//! Walls and obstacles as avoidance sees them: for a point, the nearest point of each solid.

use fleet_protocol::scenario::{Obstacle, World};

use super::lp::V2;

/// A solid that does not move.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Solid {
    /// The arena's walls: the outside of the rectangle of half-size `half` around the origin.
    Arena {
        half: V2,
    },
    /// A box: centre, half-size along its own axes, its x axis as (cos, sin).
    Box {
        center: V2,
        half: V2,
        axis: V2,
    },
    Circle {
        center: V2,
        radius: f64,
    },
}

impl Solid {
    /// Whether `p` lies inside the solid (for the arena: outside its walls), its boundary
    /// included.
    fn contains(&self, p: V2) -> bool {
        match *self {
            Solid::Arena { half } => p.x.abs() >= half.x || p.y.abs() >= half.y,
            Solid::Box { center, half, axis } => {
                let d = p - center;
                let local = V2::new(d.dot(&axis), axis.x * d.y - axis.y * d.x);
                local.x.abs() <= half.x && local.y.abs() <= half.y
            }
            Solid::Circle { center, radius } => (p - center).norm() <= radius,
        }
    }
}

/// Every wall and obstacle of a world.
#[derive(Debug, Clone, Default)]
pub struct Statics {
    solids: Vec<Solid>,
}

impl Statics {
    /// The walls and obstacles of `world`.
    pub fn of(world: &World) -> Self {
        let mut solids = vec![Solid::Arena {
            half: V2::new(0.5 * world.size[0], 0.5 * world.size[1]),
        }];
        solids.extend(world.obstacles.iter().map(|o| match *o {
            Obstacle::Box {
                center,
                size,
                angle,
            } => Solid::Box {
                center: V2::new(center[0], center[1]),
                half: V2::new(0.5 * size[0], 0.5 * size[1]),
                axis: V2::new(angle.cos(), angle.sin()),
            },
            Obstacle::Circle { center, radius } => Solid::Circle {
                center: V2::new(center[0], center[1]),
                radius,
            },
        }));
        Self { solids }
    }

    /// Calls `f` with the nearest point of every solid to `p` that lies within `range` of it
    /// (for the arena, of each of its four walls), in a fixed order. A point inside a solid
    /// has none for it.
    pub fn for_each_near(&self, p: V2, range: f64, mut f: impl FnMut(V2)) {
        for solid in &self.solids {
            match *solid {
                Solid::Arena { half } => {
                    for wall in [
                        V2::new(half.x, p.y),
                        V2::new(-half.x, p.y),
                        V2::new(p.x, half.y),
                        V2::new(p.x, -half.y),
                    ] {
                        if (wall - p).norm_squared() < range * range {
                            f(wall);
                        }
                    }
                }
                Solid::Box { center, half, axis } => {
                    let d = p - center;
                    let local = V2::new(d.dot(&axis), axis.x * d.y - axis.y * d.x);
                    let clamped = V2::new(
                        local.x.clamp(-half.x, half.x),
                        local.y.clamp(-half.y, half.y),
                    );
                    if clamped == local {
                        continue;
                    }
                    let nearest = center + axis * clamped.x + V2::new(-axis.y, axis.x) * clamped.y;
                    if (nearest - p).norm_squared() < range * range {
                        f(nearest);
                    }
                }
                Solid::Circle { center, radius } => {
                    let d = p - center;
                    let len = d.norm();
                    if len > radius && len - radius < range {
                        f(center + d * (radius / len));
                    }
                }
            }
        }
    }

    /// The distance from `p` to the nearest solid: 0 inside one (or outside the arena),
    /// infinite if there is none.
    pub fn distance(&self, p: V2) -> f64 {
        if self.solids.iter().any(|s| s.contains(p)) {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        self.for_each_near(p, f64::INFINITY, |q| best = best.min((q - p).norm()));
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(obstacles: Vec<Obstacle>) -> World {
        World {
            size: [10.0, 8.0],
            friction: 0.8,
            obstacles,
        }
    }

    fn near(s: &Statics, p: V2, range: f64) -> Vec<V2> {
        let mut out = Vec::new();
        s.for_each_near(p, range, |q| out.push(q));
        out
    }

    #[test]
    fn the_walls_nearest_points_are_found_within_range() {
        let s = Statics::of(&world(vec![]));
        assert_eq!(near(&s, V2::new(4.5, 0.0), 1.0), vec![V2::new(5.0, 0.0)]);
        assert!(near(&s, V2::zeros(), 1.0).is_empty());
        assert_eq!(s.distance(V2::new(1.0, 3.0)), 1.0);
    }

    #[test]
    fn a_rotated_box_and_a_circle() {
        let s = Statics::of(&world(vec![
            Obstacle::Box {
                center: [0.0, 0.0],
                size: [2.0, 1.0],
                angle: std::f64::consts::FRAC_PI_2,
            },
            Obstacle::Circle {
                center: [3.0, 0.0],
                radius: 1.0,
            },
        ]));
        // The box stands upright: 1 m wide in x, 2 m tall in y.
        let q = near(&s, V2::new(1.5, 0.0), 1.2);
        assert_eq!(q.len(), 2, "{q:?}");
        assert!((q[0] - V2::new(0.5, 0.0)).norm() < 1e-12);
        assert!((q[1] - V2::new(2.0, 0.0)).norm() < 1e-12);
        assert!(
            near(&s, V2::new(0.0, 0.5), 10.0).len() == 5,
            "inside the box: only the circle and walls"
        );
        assert_eq!(s.distance(V2::new(0.0, 0.5)), 0.0, "inside the box");
        assert_eq!(s.distance(V2::new(3.2, 0.1)), 0.0, "inside the circle");
        assert_eq!(s.distance(V2::new(6.0, 0.0)), 0.0, "outside the arena");
        assert!(
            (s.distance(V2::new(1.5, 0.0)) - 0.5).abs() < 1e-12,
            "between them"
        );
    }
}
