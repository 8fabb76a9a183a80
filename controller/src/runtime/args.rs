//! The standard arguments of a fleet controller process, each with the environment variable
//! `fleet run` also sets (an argument given wins).

use std::path::PathBuf;

use clap::{CommandFactory, FromArgMatches, Parser};
use fleet_protocol::wire::SCHEMA_VERSION;

use crate::api::BadInput;

/// The arguments `fleet run` passes every controller it starts (`--domain D --epoch E
/// --scenario FILE --scenario-sha256 HEX [--no-handover]`), and `--set` for a run by hand.
#[derive(Debug, Clone, clap::Args)]
pub struct StandardArgs {
    /// iceoryx2 domain of the run (the sim's --domain): processes in one domain see each
    /// other, no others.
    #[arg(long, env = "FLEET_DOMAIN")]
    pub domain: String,
    /// Epoch this controller publishes under (1 or more); the sim applies only the active
    /// epoch's commands.
    #[arg(long, env = "FLEET_EPOCH", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..))]
    pub epoch: u32,
    /// A scenario file (TOML) whose [controller] table holds this controller's settings
    /// (`fleet run` passes the epoch's frozen copy). Without it: the settings of the fleet
    /// description. The fleet itself always comes from the sim.
    #[arg(long, env = "FLEET_SCENARIO", value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// The SHA-256 the --scenario file must have (`fleet run` passes it with a frozen copy, so
    /// that a copy edited mid-run is refused, not run).
    #[arg(
        long,
        env = "FLEET_SCENARIO_SHA256",
        value_name = "HEX",
        requires = "scenario"
    )]
    pub scenario_sha256: Option<String>,
    /// Override one controller setting, e.g. --set controller.parking.k1=0.8 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Taking over from a controller that died: rebuild from the measured state instead of
    /// waiting for a handover (also FLEET_TAKEOVER=rebuild).
    #[arg(long)]
    pub no_handover: bool,
}

/// How a controller that becomes active mid-run gets its predecessor's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Takeover {
    /// Wait for the old controller's frozen state (a planned swap); rebuild if it is not
    /// this controller's format, or never comes.
    Handover,
    /// The predecessor died: rebuild from the measured state at once.
    Rebuild,
}

impl StandardArgs {
    /// `--no-handover`, else `FLEET_TAKEOVER` (`handover` or `rebuild`), else handover.
    pub fn takeover(&self) -> Result<Takeover, BadInput> {
        if self.no_handover {
            return Ok(Takeover::Rebuild);
        }
        match std::env::var("FLEET_TAKEOVER").ok().as_deref() {
            None | Some("") | Some("handover") => Ok(Takeover::Handover),
            Some("rebuild") => Ok(Takeover::Rebuild),
            Some(other) => Err(BadInput(format!(
                "FLEET_TAKEOVER={other}: expected `handover` or `rebuild`"
            ))),
        }
    }

    /// `FLEET_SCHEMA_VERSION`, if the manager set it, is this build's.
    pub fn check_schema(&self) -> anyhow::Result<()> {
        let Ok(theirs) = std::env::var("FLEET_SCHEMA_VERSION") else {
            return Ok(());
        };
        if theirs.trim() != SCHEMA_VERSION.to_string() {
            anyhow::bail!(
                "FLEET_SCHEMA_VERSION={theirs}: the manager speaks wire schema version {theirs}, \
                 this controller {SCHEMA_VERSION}: build both from the same release"
            );
        }
        Ok(())
    }
}

#[derive(Debug, Parser)]
struct Generic {
    #[command(flatten)]
    standard: StandardArgs,
}

/// Parses the process's arguments as the standard ones of a program `name` (`about` in its
/// `--help`); a usage error or `--help` ends the process as clap does (exit 2 / 0).
pub fn parse(name: &str, about: &str) -> StandardArgs {
    // clap keeps 'static names (without its `string` feature): once per process.
    let name: &'static str = Box::leak(name.to_owned().into_boxed_str());
    let about: &'static str = Box::leak(about.to_owned().into_boxed_str());
    let command = Generic::command().name(name).bin_name(name).about(about);
    let matches = command.get_matches();
    match Generic::from_arg_matches(&matches) {
        Ok(g) => g.standard,
        Err(e) => e.exit(),
    }
}
