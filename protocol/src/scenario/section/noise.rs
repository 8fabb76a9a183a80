//! `[noise]`: measurement, actuation, link and start-pose noise, and the per-robot spread of
//! the physical parameters, each drawn from the run's seed ([`crate::rng::draws`], one stream
//! per purpose: [`stream`]). Every key range-checked; all 0 (or no table) is a run without
//! noise, byte for byte. The start jitter is applied where the scenario is resolved
//! (`scenario::jitter`), the rest in the sim (`sim/src/noise/`).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::scenario::ScenarioError;

/// The largest standard deviation of a length (m) or a linear speed (m/s).
const MAX_LINEAR_SD: f64 = 10.0;
/// The largest standard deviation of a wheel's speed (rad/s).
const MAX_WHEEL_SPEED_SD: f64 = 100.0;
/// The largest spread of a physical parameter (a fraction of its value).
const MAX_SPREAD: f64 = 0.5;
/// The longest control latency (ticks).
const MAX_LATENCY_TICKS: u32 = 1_000;

#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct NoiseSection {
    /// σ of the measured position, each axis (m): what the controller sees, not the referee.
    pub position_sd: f64,
    /// σ of the measured heading (rad).
    pub heading_sd: f64,
    /// σ of the measured forward speed (m/s).
    pub velocity_sd: f64,
    /// σ of the measured yaw rate (rad/s).
    pub yaw_rate_sd: f64,
    /// σ added to each commanded wheel speed (rad/s), fresh each control tick: actuation noise.
    pub wheel_speed_sd: f64,
    /// Each robot's mass scaled by a factor drawn once, uniform in [1 − this, 1 + this).
    pub mass_spread: f64,
    /// Each robot's wheel radius within ± this fraction.
    pub wheel_radius_spread: f64,
    /// Each robot's grip (its wheels' friction) within ± this fraction of `world.friction`.
    pub grip_spread: f64,
    /// Each robot's motor torque limit within ± this fraction of `max-wheel-torque`.
    pub torque_spread: f64,
    /// Each robot's commands applied this many control ticks (command samples) late.
    pub latency_ticks: u32,
    /// The probability that a robot's command in a sample is dropped, after receipt (it keeps
    /// its previous command; dropped for longer than the command timeout in a row, the
    /// watchdog stops it).
    pub drop_probability: f64,
    /// σ of each start position's jitter, each axis (m).
    pub start_position_sd: f64,
    /// σ of each start heading's jitter (rad).
    pub start_heading_sd: f64,
}

impl Section for NoiseSection {
    const TABLE: &'static str = "noise";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.within("position-sd", self.position_sd, MAX_LINEAR_SD)?;
        k.within("heading-sd", self.heading_sd, PI)?;
        k.within("velocity-sd", self.velocity_sd, MAX_LINEAR_SD)?;
        k.within("yaw-rate-sd", self.yaw_rate_sd, MAX_WHEEL_SPEED_SD)?;
        k.within("wheel-speed-sd", self.wheel_speed_sd, MAX_WHEEL_SPEED_SD)?;
        k.within("mass-spread", self.mass_spread, MAX_SPREAD)?;
        k.within("wheel-radius-spread", self.wheel_radius_spread, MAX_SPREAD)?;
        k.within("grip-spread", self.grip_spread, MAX_SPREAD)?;
        k.within("torque-spread", self.torque_spread, MAX_SPREAD)?;
        k.count(
            "latency-ticks",
            self.latency_ticks.into(),
            0,
            MAX_LATENCY_TICKS.into(),
        )?;
        k.within("drop-probability", self.drop_probability, 1.0)?;
        k.within("start-position-sd", self.start_position_sd, MAX_LINEAR_SD)?;
        k.within("start-heading-sd", self.start_heading_sd, PI)
    }
}

/// The purpose constants of the counter-based draws ([`crate::rng::draws`]): each kind of noise
/// draws from its own stream, so turning one on never moves another's draws.
pub mod stream {
    pub const MEASUREMENT: u64 = 1;
    pub const ACTUATION: u64 = 2;
    pub const PARAMS: u64 = 3;
    pub const DROP: u64 = 4;
    pub const START: u64 = 5;
}

impl NoiseSection {
    /// `fleet check`'s line: the keys that are on, or "off".
    pub fn summary(&self) -> String {
        let on = self.on_keys();
        if on.is_empty() {
            "off (the table is given, every key 0)".into()
        } else {
            on.join(", ")
        }
    }

    /// Whether any key is on (a table with every key 0 is a run without noise).
    pub fn is_on(&self) -> bool {
        !self.on_keys().is_empty()
    }

    /// The keys that are not 0, as `key = value`, in the table's order.
    pub fn on_keys(&self) -> Vec<String> {
        let Ok(toml::Value::Table(given)) = toml::Value::try_from(self) else {
            unreachable!("a section serialises to a table")
        };
        super::keys::field_names::<Self>()
            .iter()
            .filter_map(|name| {
                let v = given.get(*name)?;
                let on = v.as_float().is_some_and(|x| x != 0.0)
                    || v.as_integer().is_some_and(|n| n != 0);
                on.then(|| format!("{name} = {v}"))
            })
            .collect()
    }

    /// Whether the controller's view of the state is noisy.
    pub fn measures(&self) -> bool {
        self.position_sd > 0.0
            || self.heading_sd > 0.0
            || self.velocity_sd > 0.0
            || self.yaw_rate_sd > 0.0
    }

    /// Whether a robot's physical parameters are spread.
    pub fn spreads(&self) -> bool {
        self.mass_spread > 0.0
            || self.wheel_radius_spread > 0.0
            || self.grip_spread > 0.0
            || self.torque_spread > 0.0
    }

    /// Whether the link delays or drops commands.
    pub fn link(&self) -> bool {
        self.latency_ticks > 0 || self.drop_probability > 0.0
    }

    /// Whether start poses are jittered.
    pub fn jitters_starts(&self) -> bool {
        self.start_position_sd > 0.0 || self.start_heading_sd > 0.0
    }
}
