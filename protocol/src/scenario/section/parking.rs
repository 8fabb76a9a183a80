//! `[controller.parking]`: the parking law's gains and the tolerances that say a robot is
//! parked (the referee's too). The resolved form ([`super::super::ParkingSettings`]) is this
//! struct.

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::scenario::ScenarioError;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct ParkingSection {
    /// Gains of V = k1·ρ·cos α; ω = k2·α + k1·(sin α cos α/α)(α + k3·δ), all > 0.
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    /// m: parked when closer than this to the goal …
    pub position_tolerance: f64,
    /// rad: … and the heading within this.
    pub heading_tolerance: f64,
}

impl Default for ParkingSection {
    fn default() -> Self {
        Self {
            k1: 0.5,
            k2: 1.2,
            k3: 0.8,
            position_tolerance: 0.05,
            heading_tolerance: 0.1,
        }
    }
}

impl ParkingSection {
    /// `fleet check`'s line: the gains and the tolerances.
    pub fn summary(&self) -> String {
        format!(
            "k1 {} k2 {} k3 {}, tolerances {} m / {} rad",
            self.k1, self.k2, self.k3, self.position_tolerance, self.heading_tolerance
        )
    }
}

impl Section for ParkingSection {
    const TABLE: &'static str = "controller.parking";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.positive("k1", &[self.k1])?;
        k.positive("k2", &[self.k2])?;
        k.positive("k3", &[self.k3])?;
        k.positive("position-tolerance", &[self.position_tolerance])?;
        k.positive("heading-tolerance", &[self.heading_tolerance])
    }
}
