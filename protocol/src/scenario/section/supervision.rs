//! `[supervision]`: what the manager does when a controller fails. The resolved form
//! ([`super::super::Supervision`]) is this struct.

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::ranges::{Zero, MAX_BACKOFF_S, MAX_RESTARTS};
use crate::scenario::{RestartPolicy, ScenarioError};

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct SupervisionSection {
    pub restart: RestartPolicy,
    /// Restarts allowed in one run, 0 to 1,000.
    pub max_restarts: u32,
    /// Seconds before the first restart, in [0, an hour]; doubled for each further one.
    pub backoff: f64,
}

impl Default for SupervisionSection {
    fn default() -> Self {
        Self {
            restart: RestartPolicy::OnFailure,
            max_restarts: 3,
            backoff: 0.2,
        }
    }
}

impl Section for SupervisionSection {
    const TABLE: &'static str = "supervision";

    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.seconds("backoff", self.backoff, Zero::Allowed, MAX_BACKOFF_S)?;
        k.count(
            "max-restarts",
            self.max_restarts.into(),
            0,
            MAX_RESTARTS.into(),
        )
    }
}
