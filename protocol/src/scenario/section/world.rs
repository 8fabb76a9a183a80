//! `[world]`: the arena, its ground and its obstacles, resolved into
//! [`World`](crate::scenario::World) (whose obstacles are the description's shapes).

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::scenario::raw::RawObstacle;
use crate::scenario::{Obstacle, ScenarioError, World};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct WorldSection {
    /// Arena `[width, height]` (m); the origin at its centre, walls around it. Required.
    pub size: [f64; 2],
    /// Ground friction coefficient μ of the wheels.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Static obstacles: boxes and circles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<RawObstacle>,
}

fn default_friction() -> f64 {
    0.8
}

impl Section for WorldSection {
    const TABLE: &'static str = "world";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.positive("size", &self.size)?;
        k.positive("friction", &[self.friction])?;
        let c = k.checker();
        for (i, o) in self.obstacles.iter().enumerate() {
            let key = format!("{}[{i}]", k.key("obstacles"));
            match *o {
                RawObstacle::Box {
                    center,
                    size,
                    angle,
                } => {
                    c.finite(&format!("{key}.box.center"), &center)?;
                    c.positive(&format!("{key}.box.size"), &size)?;
                    c.angle(&format!("{key}.box.angle"), angle)?;
                }
                RawObstacle::Circle { center, radius } => {
                    c.finite(&format!("{key}.circle.center"), &center)?;
                    c.positive(&format!("{key}.circle.radius"), &[radius])?;
                }
            }
        }
        Ok(())
    }
}

impl WorldSection {
    /// The world it describes (checked first: [`Section::check`]).
    pub fn resolved(&self) -> World {
        World {
            size: self.size,
            friction: self.friction,
            obstacles: self.obstacles.iter().map(obstacle).collect(),
        }
    }

    /// The section that resolves to `w`.
    pub fn frozen(w: &World) -> Self {
        Self {
            size: w.size,
            friction: w.friction,
            obstacles: w.obstacles.iter().map(raw_obstacle).collect(),
        }
    }
}

fn obstacle(o: &RawObstacle) -> Obstacle {
    match *o {
        RawObstacle::Box {
            center,
            size,
            angle,
        } => Obstacle::Box {
            center,
            size,
            angle,
        },
        RawObstacle::Circle { center, radius } => Obstacle::Circle { center, radius },
    }
}

fn raw_obstacle(o: &Obstacle) -> RawObstacle {
    match *o {
        Obstacle::Box {
            center,
            size,
            angle,
        } => RawObstacle::Box {
            center,
            size,
            angle,
        },
        Obstacle::Circle { center, radius } => RawObstacle::Circle { center, radius },
    }
}
