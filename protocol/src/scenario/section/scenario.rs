//! `[scenario]`: the run's name, seed and length.

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::ranges::{Zero, MAX_DURATION_S};
use crate::scenario::limits::MAX_SEED;
use crate::scenario::ScenarioError;

/// Longest `scenario.name`: it is shown in every report and names the results folder.
const MAX_NAME_CHARS: usize = 128;

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ScenarioSection {
    /// Shown in results, at most 128 characters; absent: the file's stem.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Seeds the generated fleet, 0 to `MAX_SEED` (a TOML integer).
    #[serde(default)]
    pub seed: u64,
    /// Simulated seconds, in (0, a day]. Required.
    pub duration: f64,
    /// End as soon as the referee judges every task done.
    #[serde(default = "yes")]
    pub stop_when_done: bool,
}

fn yes() -> bool {
    true
}

impl Section for ScenarioSection {
    const TABLE: &'static str = "scenario";

    /// The duration and the seed; the name is checked once resolved ([`Self::name`]).
    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.seconds("duration", self.duration, Zero::Refused, MAX_DURATION_S)?;
        if self.seed > MAX_SEED {
            return Err(k.fail(
                "seed",
                format!(
                    "must be in [0, {MAX_SEED}] (a TOML integer, as every process reads it), got {}",
                    self.seed
                ),
            ));
        }
        Ok(())
    }
}

impl ScenarioSection {
    /// The run's name: the file's, or `default_name`; not empty, not too long.
    pub(crate) fn name(&self, k: &Keys<Self>, default_name: &str) -> Result<String, ScenarioError> {
        let name = self.name.clone().unwrap_or_else(|| default_name.to_owned());
        if name.trim().is_empty() {
            return Err(k.fail("name", "must not be empty"));
        }
        let name_chars = name.chars().count();
        if name_chars > MAX_NAME_CHARS {
            return Err(k.fail(
                "name",
                format!(
                    "is {name_chars} characters long, over the limit of {MAX_NAME_CHARS} \
                     (without a name, the file's name is used)"
                ),
            ));
        }
        Ok(name)
    }
}
