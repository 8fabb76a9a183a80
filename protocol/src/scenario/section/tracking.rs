//! `[controller.tracking]` and `[controller.pure-pursuit]`: the two trackers' settings, which
//! resolve together into [`TrackingSettings`](crate::scenario::TrackingSettings).

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::scenario::ScenarioError;

/// The flatness tracking law and the references' time scaling.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct TrackingSection {
    /// Position gains in x, y (> 0).
    pub kp: [f64; 2],
    /// Velocity gains in x, y (> 0).
    pub kd: [f64; 2],
    /// Hand over to the parking law this close to the end of the reference (m).
    pub switch_distance: f64,
    /// The reference is time-scaled to this fraction of v-max / omega-max, in (0, 1].
    pub speed_margin: f64,
}

impl Default for TrackingSection {
    fn default() -> Self {
        Self {
            kp: [2.0, 2.0],
            kd: [1.5, 1.5],
            switch_distance: 0.3,
            speed_margin: 0.9,
        }
    }
}

impl Section for TrackingSection {
    const TABLE: &'static str = "controller.tracking";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.positive("kp", &self.kp)?;
        k.positive("kd", &self.kd)?;
        k.positive("switch-distance", &[self.switch_distance])?;
        k.positive("speed-margin", &[self.speed_margin])?;
        if self.speed_margin > 1.0 {
            return Err(k.fail(
                "speed-margin",
                format!(
                    "{} is above 1: the reference would exceed the limits",
                    self.speed_margin
                ),
            ));
        }
        Ok(())
    }
}

/// Pure pursuit: chase a look-ahead point on the path.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct PurePursuitSection {
    /// The look-ahead distance (m, straight line from the robot).
    pub lookahead: f64,
    /// The regulated speed never drops below this before the end (m/s).
    pub min_speed: f64,
}

impl Default for PurePursuitSection {
    fn default() -> Self {
        Self {
            lookahead: 0.6,
            min_speed: 0.1,
        }
    }
}

impl Section for PurePursuitSection {
    const TABLE: &'static str = "controller.pure-pursuit";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.positive("lookahead", &[self.lookahead])?;
        k.positive("min-speed", &[self.min_speed])
    }
}
