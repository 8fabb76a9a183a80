//! The command-line arguments that name a run, shared by `fleet-sim` and `fleet-controller`
//! (the two must be started with the same ones).

use std::path::PathBuf;

use crate::domain::{validate_domain, DomainError};
use crate::scenario::{self, Overrides, ResolvedScenario, ScenarioError};

#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct RunTarget {
    /// Scenario file (TOML): the sim and the controller of one run read the same one.
    #[arg(long)]
    pub scenario: PathBuf,
    /// iceoryx2 domain of the run: processes in one domain see each other, no others.
    #[arg(long)]
    pub domain: String,
    /// Fleet size: the explicit robots stay, [fleet] generates the rest.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Override one scenario setting, e.g. --set controller.parking.k1=0.8 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// The SHA-256 the scenario file must have (the manager passes it with a frozen copy, so
    /// that a copy edited mid-run is refused, not run).
    #[arg(long, hide = true, value_name = "HEX")]
    pub scenario_sha256: Option<String>,
}

impl RunTarget {
    pub fn check_domain(&self) -> Result<(), DomainError> {
        validate_domain(&self.domain)
    }

    /// Reads, checks and resolves the scenario with `overrides` (a regular file, bounded,
    /// read without blocking: [`scenario::read`]).
    pub fn load(&self, overrides: &Overrides) -> Result<ResolvedScenario, ScenarioError> {
        match &self.scenario_sha256 {
            Some(sha256) => scenario::load_fingerprinted(&self.scenario, sha256, overrides),
            None => scenario::load(&self.scenario, overrides),
        }
    }

    /// The overrides these arguments lay over the scenario file.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            robots: self.robots,
            sets: self.sets.clone(),
            ..Default::default()
        }
    }
}
