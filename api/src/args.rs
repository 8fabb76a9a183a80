//! The standard arguments of a fleet controller process, defined once: every controller
//! parses them ([`parse`], or flattened into its own command line), each with the environment
//! variable the manager also sets (an argument given wins), and the manager renders them into
//! the argv and environment it starts a controller with ([`StandardArgs::to_args`],
//! [`StandardArgs::to_env`]), so what it passes and what a controller knows cannot drift apart
//! (the tests parse back what is rendered). The Python package's `fleet.launch` parses the
//! same flags and variables.

use std::ffi::OsString;
use std::path::PathBuf;

use clap::{CommandFactory, FromArgMatches, Parser};
use fleet_protocol::scenario::groups::{self, GroupChoice};
use fleet_protocol::wire::SCHEMA_VERSION;

use crate::fleet::Fleet;
use crate::BadInput;

/// How a controller that becomes active mid-run gets its predecessor's state
/// (`FLEET_TAKEOVER`, `--no-handover`).
pub use fleet_protocol::takeover::Takeover;

/// The variable that says how to take over ([`Takeover`]'s word).
pub const TAKEOVER_ENV: &str = "FLEET_TAKEOVER";
/// The variable with the manager's wire schema version, which a controller checks is its own.
pub const SCHEMA_VERSION_ENV: &str = "FLEET_SCHEMA_VERSION";

/// The arguments `fleet run` passes every controller it starts (`--domain D --epoch E
/// --group NAME --scenario FILE --scenario-sha256 HEX [--no-handover]`), and `--set` for a
/// run by hand.
#[derive(Debug, Clone, PartialEq, Eq, clap::Args)]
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

impl StandardArgs {
    /// `--no-handover`, else `FLEET_TAKEOVER` (`handover` or `rebuild`), else handover.
    pub fn takeover(&self) -> Result<Takeover, BadInput> {
        self.takeover_given(std::env::var(TAKEOVER_ENV).ok().as_deref())
    }

    /// [`takeover`](Self::takeover) with `FLEET_TAKEOVER` = `word` (`None`: unset).
    fn takeover_given(&self, word: Option<&str>) -> Result<Takeover, BadInput> {
        if self.no_handover {
            return Ok(Takeover::Rebuild);
        }
        let word = word.unwrap_or_default();
        Takeover::parse(word).ok_or_else(|| {
            BadInput(format!(
                "{TAKEOVER_ENV}={word}: expected `handover` or `rebuild`"
            ))
        })
    }

    /// The index of this controller's group among `fleet`'s: `--group`'s, or the only one;
    /// bad input naming the groups when the name is unknown, or absent with several groups.
    pub fn group_index(&self, fleet: &Fleet) -> Result<usize, BadInput> {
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
        check_schema_given(std::env::var(SCHEMA_VERSION_ENV).ok().as_deref())
    }
}

/// `FLEET_SCHEMA_VERSION` = `theirs` (`None`: unset) is this build's, or unset.
fn check_schema_given(theirs: Option<&str>) -> anyhow::Result<()> {
    let Some(theirs) = theirs else {
        return Ok(());
    };
    if theirs.trim() != SCHEMA_VERSION.to_string() {
        anyhow::bail!(
            "{SCHEMA_VERSION_ENV}={theirs}: the manager speaks wire schema version {theirs}, \
             this controller {SCHEMA_VERSION}: build both from the same release"
        );
    }
    Ok(())
}

/// What the manager starts a controller with.
impl StandardArgs {
    /// The arguments that parse back to `self`, in the order `fleet run` has always passed
    /// them: `--domain D --epoch E [--group NAME] [--scenario FILE] [--scenario-sha256 HEX]
    /// [--set KEY=VALUE]… [--no-handover]`.
    pub fn to_args(&self) -> Vec<OsString> {
        let mut v: Vec<OsString> = vec![
            "--domain".into(),
            self.domain.as_str().into(),
            "--epoch".into(),
            self.epoch.to_string().into(),
        ];
        if let Some(group) = &self.group {
            v.extend(["--group".into(), group.into()]);
        }
        if let Some(file) = &self.scenario {
            v.extend(["--scenario".into(), file.into()]);
        }
        if let Some(sha256) = &self.scenario_sha256 {
            v.extend(["--scenario-sha256".into(), sha256.into()]);
        }
        for set in &self.sets {
            v.extend(["--set".into(), set.into()]);
        }
        if self.no_handover {
            v.push("--no-handover".into());
        }
        v
    }

    /// The same in the environment, for a controller that reads its variables rather than its
    /// arguments (each `FLEET_*` of an argument, `--set` has none), with `FLEET_TAKEOVER`
    /// (`rebuild` with `--no-handover`, else `handover`) and `FLEET_SCHEMA_VERSION` (this
    /// build's wire schema, which the controller checks is its own).
    pub fn to_env(&self) -> Vec<(&'static str, OsString)> {
        let mut env: Vec<(&'static str, OsString)> = vec![
            ("FLEET_DOMAIN", self.domain.as_str().into()),
            ("FLEET_EPOCH", self.epoch.to_string().into()),
        ];
        if let Some(group) = &self.group {
            env.push(("FLEET_GROUP", group.into()));
        }
        if let Some(file) = &self.scenario {
            env.push(("FLEET_SCENARIO", file.into()));
        }
        if let Some(sha256) = &self.scenario_sha256 {
            env.push(("FLEET_SCENARIO_SHA256", sha256.into()));
        }
        let takeover = match self.no_handover {
            true => Takeover::Rebuild,
            false => Takeover::Handover,
        };
        env.push((TAKEOVER_ENV, takeover.as_str().into()));
        env.push((SCHEMA_VERSION_ENV, SCHEMA_VERSION.to_string().into()));
        env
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
    fn two_groups() -> Fleet {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml");
        let mut fleet = scenario::load(&demo, &Overrides::default()).unwrap();
        let n = fleet.robots.len();
        let group = |name: &str, robots: Vec<usize>| Group {
            name: name.into(),
            robots,
            ..Group::whole_fleet(n, ControllerProgram::Builtin, false)
        };
        fleet.groups = vec![group("left", vec![0]), group("right", (1..n).collect())];
        Fleet::of(&fleet)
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

    /// Arguments as `fleet run` starts a controller with, and as a run by hand may give them.
    fn examples() -> [StandardArgs; 2] {
        let launched = StandardArgs {
            domain: "20261212-184812-3f2a".into(),
            epoch: 3,
            scenario: Some("/out/scenario-e3.toml".into()),
            scenario_sha256: Some("ab".repeat(32)),
            group: Some("candidate".into()),
            sets: Vec::new(),
            no_handover: true,
        };
        let by_hand = StandardArgs {
            domain: "d".into(),
            epoch: 1,
            scenario: None,
            scenario_sha256: None,
            group: None,
            sets: vec![
                "controller.parking.k1=0.8".into(),
                "controller.avoidance.enabled=true".into(),
            ],
            no_handover: false,
        };
        [launched, by_hand]
    }

    fn parse_back(argv: Vec<OsString>) -> StandardArgs {
        let argv = std::iter::once(OsString::from("controller")).chain(argv);
        Generic::try_parse_from(argv).unwrap().standard
    }

    #[test]
    fn what_is_rendered_parses_back_the_same() {
        for args in examples() {
            assert_eq!(parse_back(args.to_args()), args);
        }
    }

    /// Each variable of `to_env` is the one its argument reads (clap's `env`), with the value
    /// that parses back to the same; `--set` has none, so the sets are left out.
    #[test]
    fn the_environment_says_what_the_arguments_say() {
        for args in examples() {
            let env = args.to_env();
            let mut argv = Vec::new();
            for arg in Generic::command().get_arguments() {
                let Some(name) = arg.get_env() else { continue };
                let Some((_, value)) = env.iter().find(|(n, _)| name == *n) else {
                    continue;
                };
                argv.extend([
                    format!("--{}", arg.get_long().unwrap()).into(),
                    value.clone(),
                ]);
            }
            let read: Vec<_> = Generic::command()
                .get_arguments()
                .filter_map(|a| a.get_env().map(|e| e.to_owned()))
                .collect();
            for (name, _) in &env {
                let known = read.iter().any(|e| e == name);
                assert!(
                    known || [TAKEOVER_ENV, SCHEMA_VERSION_ENV].contains(name),
                    "{name}"
                );
            }
            let from_env = parse_back(argv);
            let expected = StandardArgs {
                sets: Vec::new(),
                no_handover: false,
                ..args.clone()
            };
            assert_eq!(from_env, expected);
            let word = |name: &str| {
                let value = &env.iter().find(|(n, _)| *n == name).unwrap().1;
                value.to_str().unwrap().to_owned()
            };
            let takeover = from_env.takeover_given(Some(&word(TAKEOVER_ENV))).unwrap();
            assert_eq!(takeover, args.takeover_given(None).unwrap());
            check_schema_given(Some(&word(SCHEMA_VERSION_ENV))).unwrap();
        }
    }

    #[test]
    fn the_takeover_is_rebuild_with_no_handover_else_the_variables_word() {
        let [rebuild, handover] = examples();
        assert_eq!(
            rebuild.takeover_given(Some("handover")).unwrap(),
            Takeover::Rebuild
        );
        assert_eq!(handover.takeover_given(None).unwrap(), Takeover::Handover);
        assert_eq!(
            handover.takeover_given(Some("rebuild")).unwrap(),
            Takeover::Rebuild
        );
        let bad = handover.takeover_given(Some("later")).unwrap_err();
        assert!(bad.0.contains("FLEET_TAKEOVER=later"), "{bad}");
        let other = check_schema_given(Some("999")).unwrap_err();
        assert!(other.to_string().contains("schema version 999"), "{other}");
    }
}
