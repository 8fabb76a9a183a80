//! `[controller.avoidance]`: reciprocal velocity-obstacle avoidance between each robot's task
//! law and its command. The resolved form ([`super::super::AvoidanceSettings`]) is this struct.

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::scenario::{RobotParams, ScenarioError};

/// The longest horizon a scenario may ask for (s).
const MAX_HORIZON_S: f64 = 60.0;
/// The most neighbours a robot may consider.
const MAX_NEIGHBOURS: u32 = 64;
/// The largest avoidance radius (m).
const MAX_RADIUS_M: f64 = 10.0;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct AvoidanceSection {
    pub enabled: bool,
    /// How far ahead (s) a neighbour's velocity obstacle reaches, in (0, 60].
    pub time_horizon: f64,
    /// At most this many nearest neighbours are considered per robot, 1 to 64.
    pub neighbours: u32,
    /// A robot's radius for avoidance (m, in (0, 10]); absent: its footprint's circumscribed
    /// circle plus [`AvoidanceSection::RADIUS_MARGIN`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// How far ahead (s) walls and obstacles are avoided, in (0, 60].
    pub obstacle_horizon: f64,
}

impl AvoidanceSection {
    /// Added to the circumscribed circle when no `radius` is given (m).
    pub const RADIUS_MARGIN: f64 = 0.05;
    pub const DEFAULT: Self = Self {
        enabled: false,
        time_horizon: 2.0,
        neighbours: 10,
        radius: None,
        obstacle_horizon: 1.0,
    };

    /// The avoidance radius of a robot with `params`.
    pub fn radius_of(&self, params: &RobotParams) -> f64 {
        self.radius
            .unwrap_or(params.bounding_radius() + Self::RADIUS_MARGIN)
    }

    /// `fleet check`'s line: `off`, or `on` with its settings.
    pub fn summary(&self) -> String {
        if !self.enabled {
            return "off".into();
        }
        let radius = match self.radius {
            Some(r) => format!("{r} m"),
            None => format!("footprint + {} m", Self::RADIUS_MARGIN),
        };
        format!(
            "on (time-horizon {} s, {} neighbours, radius {radius}, obstacle-horizon {} s)",
            self.time_horizon, self.neighbours, self.obstacle_horizon
        )
    }
}

impl Default for AvoidanceSection {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Section for AvoidanceSection {
    const TABLE: &'static str = "controller.avoidance";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.positive_at_most("time-horizon", self.time_horizon, MAX_HORIZON_S)?;
        k.positive_at_most("obstacle-horizon", self.obstacle_horizon, MAX_HORIZON_S)?;
        k.positive_at_most("radius", self.radius.unwrap_or(1.0), MAX_RADIUS_M)?;
        k.count(
            "neighbours",
            self.neighbours.into(),
            1,
            MAX_NEIGHBOURS.into(),
        )
    }
}
