//! The standard arguments of a fleet controller process, each with the environment variable
//! `fleet run` also sets (an argument given wins).

use std::path::PathBuf;

use clap::{CommandFactory, FromArgMatches, Parser};
use fleet_protocol::scenario::groups::{self, GroupChoice};
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::SCHEMA_VERSION;

use crate::api::BadInput;

/// The arguments `fleet run` passes every controller it starts (`--domain D --epoch E
/// --group NAME --scenario FILE --scenario-sha256 HEX [--no-handover]`), and `--set` for a
/// run by hand.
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
    /// The controller group this controller drives (`[[controllers]] name`). Without it: the
    /// fleet description's only group (an error when it has several); empty is none.
    #[arg(long, env = "FLEET_GROUP", value_name = "NAME")]
    pub group: Option<String>,
    /// Override one controller setting, e.g. --set controller.parking.k1=0.8 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Taking over from a controller that died: rebuild from the measured state instead of
    /// waiting for a handover (also FLEET_TAKEOVER=rebuild).
    #[arg(long)]
    pub no_handover: bool,
}

/// How a controller that becomes active mid-run gets its predecessor's state.
pub use fleet_protocol::takeover::Takeover;
impl StandardArgs {
    /// `--no-handover`, else `FLEET_TAKEOVER` (`handover` or `rebuild`), else handover.
    pub fn takeover(&self) -> Result<Takeover, BadInput> {
        if self.no_handover {
            return Ok(Takeover::Rebuild);
        }
        let word = std::env::var("FLEET_TAKEOVER").unwrap_or_default();
        Takeover::parse(&word).ok_or_else(|| {
            BadInput(format!(
                "FLEET_TAKEOVER={word}: expected `handover` or `rebuild`"
            ))
        })
    }

    /// The index of this controller's group among `fleet`'s: `--group`'s, or the only one;
    /// bad input naming the groups when the name is unknown, or absent with several groups.
    pub fn group_index(&self, fleet: &ResolvedScenario) -> Result<usize, BadInput> {
        let names: Vec<&str> = fleet.groups.iter().map(|g| g.name.as_str()).collect();
        // FLEET_GROUP= (empty) is no group, as an unset one.
        let name = self.group.as_deref().filter(|name| !name.is_empty());
        groups::choose(&names, name).map_err(|e| match e {
            GroupChoice::Unknown { name, names } => BadInput(format!(
                "--group {name}: the fleet has no such controller group (its groups: {})",
                groups::group_names(&names)
            )),
            GroupChoice::Ambiguous { names } => BadInput(format!(
                "the fleet has {} controller groups ({}): say which this controller drives \
                 with --group NAME (or FLEET_GROUP)",
                names.len(),
                groups::group_names(&names)
            )),
        })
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

#[cfg(test)]
mod tests {
    use fleet_protocol::scenario::{self, ControllerProgram, Group, Overrides};

    use super::*;

    fn args(group: Option<&str>) -> StandardArgs {
        let mut argv = vec!["c", "--domain", "d"];
        if let Some(g) = group {
            argv.extend(["--group", g]);
        }
        Generic::try_parse_from(argv).unwrap().standard
    }

    /// The demo fleet split in two groups, "left" (robot 0) and "right" (the rest).
    fn two_groups() -> ResolvedScenario {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml");
        let mut fleet = scenario::load(&demo, &Overrides::default()).unwrap();
        let n = fleet.robots.len();
        let group = |name: &str, robots: Vec<usize>| Group {
            name: name.into(),
            robots,
            ..Group::whole_fleet(n, ControllerProgram::Builtin, false)
        };
        fleet.groups = vec![group("left", vec![0]), group("right", (1..n).collect())];
        fleet
    }

    #[test]
    fn the_group_is_the_named_one_or_the_only_one_else_bad_input_naming_the_groups() {
        let two = two_groups();
        assert_eq!(args(Some("right")).group_index(&two).unwrap(), 1);
        let unknown = args(Some("middle")).group_index(&two).unwrap_err();
        assert!(unknown.0.contains("--group middle"), "{unknown}");
        assert!(unknown.0.contains("left, right"), "{unknown}");
        if std::env::var_os("FLEET_GROUP").is_none() {
            let empty = args(Some("")).group_index(&two).unwrap_err();
            assert!(empty.0.contains("say which"), "{empty}");
            let absent = args(None).group_index(&two).unwrap_err();
            assert!(
                absent.0.contains("2 controller groups (left, right)"),
                "{absent}"
            );
            let mut one = two.clone();
            one.groups.truncate(1);
            assert_eq!(args(None).group_index(&one).unwrap(), 0);
        }
    }
}
