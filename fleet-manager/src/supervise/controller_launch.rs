//! Starting a controller epoch: any program, with the standard arguments and environment
//! that every launched controller gets (the built-in one too):
//! `<command words…> --domain D --epoch E --group NAME --scenario FILE --scenario-sha256 HEX
//! [--no-handover]`, and `FLEET_DOMAIN`, `FLEET_EPOCH`, `FLEET_GROUP`, `FLEET_SCENARIO`,
//! `FLEET_SCENARIO_SHA256`, `FLEET_TAKEOVER` (`handover` | `rebuild`), `FLEET_SCHEMA_VERSION`.
//! A group's first epoch has a frozen scenario of its own (`scenario-e<E>.toml`, the group's
//! `settings` laid into `[controller]`) when the group has settings, else the run's.

use std::ffi::OsString;
use std::path::PathBuf;

use anyhow::Result;
use fleet_api::StandardArgs;
use fleet_protocol::scenario::ControllerProgram;

use super::RunSetup;
use crate::launch::{ChildProcess, Program};

/// What a controller epoch is started from: its group, its frozen scenario (whose
/// `[controller]` table is this epoch's settings), that file's fingerprint, and its program.
#[derive(Debug, Clone)]
pub struct EpochLaunch {
    /// The group (an index into the scenario's `groups`).
    pub group: usize,
    pub path: PathBuf,
    pub sha256: String,
    pub program: ControllerProgram,
}

impl EpochLaunch {
    /// The run's own copy (`<out>/scenario.toml`) with group `group`'s program.
    pub fn of_run(setup: &RunSetup, group: usize) -> Self {
        let program = match setup.scenario.groups.get(group) {
            Some(g) if setup.scenario.explicit_groups => g.program.clone(),
            _ => setup.scenario.controller_program.clone(),
        };
        Self {
            group,
            path: setup.frozen_path.to_owned(),
            sha256: setup.frozen_sha256.to_owned(),
            program,
        }
    }
}

pub use fleet_protocol::takeover::Takeover;

/// The standard arguments and environment of a launched controller ([`StandardArgs`]'s
/// rendering, the one definition that controllers parse).
pub fn standard_args(
    domain: &str,
    epoch: u32,
    group: &str,
    launch: &EpochLaunch,
    takeover: Takeover,
) -> (Vec<OsString>, Vec<(&'static str, OsString)>) {
    let standard = StandardArgs {
        domain: domain.to_owned(),
        epoch,
        scenario: Some(launch.path.clone()),
        scenario_sha256: Some(launch.sha256.clone()),
        group: Some(group.to_owned()),
        sets: Vec::new(),
        no_handover: takeover == Takeover::Rebuild,
    };
    (standard.to_args(), standard.to_env())
}

/// Starts the controller of `epoch`, its output in `<out>/controller-e<epoch>.log`, on the
/// core `--pin` gives its group on a machine of `ncpu` cores.
pub fn spawn(
    setup: &RunSetup,
    epoch: u32,
    launch: &EpochLaunch,
    takeover: Takeover,
    ncpu: usize,
) -> Result<ChildProcess> {
    let group = &setup.scenario.groups[launch.group].name;
    let (args, env) = standard_args(setup.domain, epoch, group, launch, takeover);
    let log = setup.out_dir.join(format!("controller-e{epoch}.log"));
    let core = setup.pin.controller_core(launch.group, ncpu);
    let program = Program::controller(&launch.program)?;
    let child = ChildProcess::spawn("fleet-controller", &program, &args, &env, &log, core)?;
    Ok(match &launch.program {
        ControllerProgram::Builtin => child,
        command => child.labelled(format!("controller `{command}`")),
    })
}

/// How a controller epoch is named in messages: `epoch 2 (builtin)`, `epoch 3 (python3
/// park.py)`.
pub fn named(epoch: u32, program: &ControllerProgram) -> String {
    format!("epoch {epoch} ({program})")
}

#[cfg(test)]
mod tests {
    use fleet_protocol::wire::SCHEMA_VERSION;

    use super::*;

    #[test]
    fn the_standard_arguments_and_environment_say_the_same() {
        let launch = EpochLaunch {
            group: 1,
            path: "/out/scenario-e3.toml".into(),
            sha256: "ab12".into(),
            program: ControllerProgram::Builtin,
        };
        let (args, env) = standard_args("run-1", 3, "candidate", &launch, Takeover::Rebuild);
        let args: Vec<String> = args.iter().map(|a| a.to_string_lossy().into()).collect();
        assert_eq!(
            args,
            [
                "--domain",
                "run-1",
                "--epoch",
                "3",
                "--group",
                "candidate",
                "--scenario",
                "/out/scenario-e3.toml",
                "--scenario-sha256",
                "ab12",
                "--no-handover"
            ]
        );
        let get = |k: &str| env.iter().find(|(n, _)| *n == k).unwrap().1.clone();
        assert_eq!(get("FLEET_DOMAIN"), "run-1");
        assert_eq!(get("FLEET_EPOCH"), "3");
        assert_eq!(get("FLEET_GROUP"), "candidate");
        assert_eq!(get("FLEET_SCENARIO"), "/out/scenario-e3.toml");
        assert_eq!(get("FLEET_SCENARIO_SHA256"), "ab12");
        assert_eq!(get("FLEET_TAKEOVER"), "rebuild");
        assert_eq!(
            get("FLEET_SCHEMA_VERSION"),
            SCHEMA_VERSION.to_string().as_str()
        );
        let (args, env) = standard_args("run-1", 2, "candidate", &launch, Takeover::Handover);
        assert!(!args.contains(&"--no-handover".into()));
        assert!(env.contains(&("FLEET_TAKEOVER", "handover".into())));
    }
}
