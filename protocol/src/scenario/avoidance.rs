//! Checks `[controller.avoidance]`.

use super::raw::AvoidanceSection;
use super::validate::Checker;
use super::{AvoidanceSettings, ScenarioError};

/// The longest horizon a scenario may ask for (s).
const MAX_HORIZON_S: f64 = 60.0;
/// The most neighbours a robot may consider.
const MAX_NEIGHBOURS: u32 = 64;
/// The largest avoidance radius (m).
const MAX_RADIUS_M: f64 = 10.0;

pub(super) fn check(c: &Checker, a: &AvoidanceSection) -> Result<AvoidanceSettings, ScenarioError> {
    for (key, value, max) in [
        (
            "controller.avoidance.time-horizon",
            a.time_horizon,
            MAX_HORIZON_S,
        ),
        (
            "controller.avoidance.obstacle-horizon",
            a.obstacle_horizon,
            MAX_HORIZON_S,
        ),
        (
            "controller.avoidance.radius",
            a.radius.unwrap_or(1.0),
            MAX_RADIUS_M,
        ),
    ] {
        c.positive(key, &[value])?;
        if value > max {
            return Err(c.fail(key, format!("{value} is above the limit of {max}")));
        }
    }
    crate::ranges::count(a.neighbours.into(), 1, MAX_NEIGHBOURS.into())
        .map_err(|e| c.fail("controller.avoidance.neighbours", e))?;
    Ok(AvoidanceSettings {
        enabled: a.enabled,
        time_horizon: a.time_horizon,
        neighbours: a.neighbours,
        radius: a.radius,
        obstacle_horizon: a.obstacle_horizon,
    })
}
