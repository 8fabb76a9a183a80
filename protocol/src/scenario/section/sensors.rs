//! `[sensors]`: what each robot senses (issue 24, whose key names are the contract): a range
//! scan (`[sensors.lidar]`), its neighbours' range and bearing (`[sensors.neighbours]`) and
//! contact (`[sensors.contact]`). Parsed, range-checked and frozen when given; nothing
//! simulates them yet, so a sensor turned on is refused by name rather than silently ignored.

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::scenario::validate::Checker;
use crate::scenario::ScenarioError;

/// The most beams of one scan.
const MAX_BEAMS: u32 = 4_096;
/// The longest lidar range or neighbour radius (m).
const MAX_RANGE_M: f64 = 1_000.0;
/// The largest standard deviation of a measured range (m).
const MAX_RANGE_SD: f64 = 10.0;
/// The most neighbours one robot may sense.
const MAX_NEIGHBOURS: u32 = 256;

#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct SensorsSection {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lidar: Option<LidarSection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub neighbours: Option<NeighboursSection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactSection>,
}

impl SensorsSection {
    /// `fleet check`'s line for a given table: which sensors it declares (only off is
    /// accepted).
    pub fn summary(&self) -> String {
        let given: Vec<&str> = [
            self.lidar.map(|_| "lidar"),
            self.neighbours.map(|_| "neighbours"),
            self.contact.map(|_| "contact"),
        ]
        .into_iter()
        .flatten()
        .collect();
        let given = if given.is_empty() {
            "none".to_owned()
        } else {
            given.join(", ")
        };
        format!("off (declared: {given}; sensors are not simulated in this release)")
    }

    /// Each given sensor's checks, the lidar's rate against the run's control rate.
    pub(crate) fn check_all(&self, c: &Checker, control_hz: u32) -> Result<(), ScenarioError> {
        if let Some(lidar) = &self.lidar {
            lidar.check_rate(&Keys::new(c), control_hz)?;
            lidar.checked(c)?;
        }
        if let Some(neighbours) = &self.neighbours {
            neighbours.checked(c)?;
        }
        if let Some(contact) = &self.contact {
            contact.checked(c)?;
        }
        Ok(())
    }
}

/// A planar range scan from the chassis centre; a table with `beams` turns it on.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct LidarSection {
    /// Beams per scan, 1 to 4,096; absent: the lidar is off.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beams: Option<u32>,
    /// The field of view (rad), in (0, 2π].
    pub fov: f64,
    /// `[min, max]` (m): no hit within it reads NaN.
    pub range: [f64; 2],
    /// Scans per simulated second, a divisor of the control rate; absent: the control rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<u32>,
    /// σ of each measured range (m), drawn from the run's seed.
    pub noise_sd: f64,
    /// The probability that a beam reads NaN.
    pub dropout: f64,
}

impl Default for LidarSection {
    fn default() -> Self {
        Self {
            beams: None,
            fov: TAU,
            range: [0.1, 10.0],
            rate_hz: None,
            noise_sd: 0.0,
            dropout: 0.0,
        }
    }
}

impl LidarSection {
    fn check_rate(&self, k: &Keys<Self>, control_hz: u32) -> Result<(), ScenarioError> {
        let Some(rate) = self.rate_hz else {
            return Ok(());
        };
        k.count("rate-hz", rate.into(), 1, control_hz.into())?;
        if !control_hz.is_multiple_of(rate) {
            return Err(k.fail(
                "rate-hz",
                format!("{rate} does not divide timing.control-hz = {control_hz}"),
            ));
        }
        Ok(())
    }
}

impl Section for LidarSection {
    const TABLE: &'static str = "sensors.lidar";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        if let Some(beams) = self.beams {
            k.count("beams", beams.into(), 1, MAX_BEAMS.into())?;
        }
        k.positive_at_most("fov", self.fov, TAU)?;
        let [near, far] = self.range;
        k.within("range", near, MAX_RANGE_M)?;
        k.positive_at_most("range", far, MAX_RANGE_M)?;
        if near >= far {
            return Err(k.fail(
                "range",
                format!("[{near}, {far}] is not [min, max] with min < max"),
            ));
        }
        k.within("noise-sd", self.noise_sd, MAX_RANGE_SD)?;
        k.within("dropout", self.dropout, 1.0)?;
        match self.beams {
            Some(_) => Err(k.not_simulated("beams", "the lidar")),
            None => Ok(()),
        }
    }
}

/// Range and bearing of the nearest robots (as ARGoS's); a table with `radius` turns it on.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct NeighboursSection {
    /// How far (m) a robot senses others, in (0, 1000]; absent: the sensor is off.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// At most this many nearest robots, 1 to 256.
    pub max: u32,
    /// Whether walls and obstacles block the view.
    pub line_of_sight: bool,
    /// σ of each measured range (m); bearings get σ / range.
    pub noise_sd: f64,
}

impl Default for NeighboursSection {
    fn default() -> Self {
        Self {
            radius: None,
            max: 8,
            line_of_sight: false,
            noise_sd: 0.0,
        }
    }
}

impl Section for NeighboursSection {
    const TABLE: &'static str = "sensors.neighbours";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        if let Some(radius) = self.radius {
            k.positive_at_most("radius", radius, MAX_RANGE_M)?;
        }
        k.count("max", self.max.into(), 1, MAX_NEIGHBOURS.into())?;
        k.within("noise-sd", self.noise_sd, MAX_RANGE_SD)?;
        match self.radius {
            Some(_) => Err(k.not_simulated("radius", "the neighbour sensor")),
            None => Ok(()),
        }
    }
}

/// Whether the robot touches another robot, a wall or an obstacle this tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct ContactSection {
    pub enabled: bool,
}

impl Section for ContactSection {
    const TABLE: &'static str = "sensors.contact";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        if self.enabled {
            return Err(k.not_simulated("enabled", "the contact sensor"));
        }
        Ok(())
    }
}
