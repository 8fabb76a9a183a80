//! An epoch's own frozen scenario: the run's, with its group's `settings` and a swap's
//! settings laid into `[controller]`, written to `<out>/scenario-e<E>.toml` for that epoch's
//! controller (which resolves its settings from its `--scenario` file as ever).

use fleet_protocol::scenario::{self, settings, ControllerProgram, Overrides, ResolvedScenario};

use super::controller_launch::EpochLaunch;
use super::errors::EpochScenarioError;
use super::RunSetup;

/// The launch of group `g`'s first epoch (g + 1): the run's `scenario.toml` when the group
/// has no `settings` (so a run without `[[controllers]]` is as before), else a frozen file of
/// its own with them in `[controller]`.
pub fn first_launch(setup: &RunSetup, g: usize) -> Result<EpochLaunch, EpochScenarioError> {
    let run = EpochLaunch::of_run(setup, g);
    if setup.scenario.groups[g].settings.is_empty() {
        return Ok(run);
    }
    let s = resolve(setup, g, &[], None)?;
    freeze(setup, g as u32 + 1, g, &s, run.program)
}

/// The settings of an epoch of group `g`: the run's frozen scenario with the group's
/// `settings`, then `sets` and the `[controller]` table (TOML text, from `fleet swap
/// --scenario`) laid over it. They must resolve, change only the controller, and give
/// buildable references (an error here is the request's fault: bad input). Nothing here
/// reads a user's file: the run's scenario is in memory, the table came over the wire.
pub fn resolve(
    setup: &RunSetup,
    g: usize,
    sets: &[String],
    controller: Option<&str>,
) -> Result<ResolvedScenario, EpochScenarioError> {
    for set in sets {
        settings::check_swap_setting(set).map_err(|why| EpochScenarioError::Setting {
            set: set.clone(),
            why,
        })?;
    }
    let controller = match controller {
        None => None,
        Some(text) => {
            let mut t: toml::Table = text.parse()?;
            match t.remove("controller") {
                Some(toml::Value::Table(c)) => Some(c),
                _ => return Err(EpochScenarioError::NoTable),
            }
        }
    };
    let mut all_sets = setup.scenario.groups[g].settings.clone();
    all_sets.extend_from_slice(sets);
    let overrides = Overrides {
        sets: all_sets,
        controller,
        ..Default::default()
    };
    let origin = setup.frozen_path.display().to_string();
    let mut s = scenario::parse(setup.frozen_text, &origin, &setup.scenario.name, &overrides)?;
    fleet_protocol::reference::check_all(&s)?;
    s.source = setup.scenario.source.clone();
    s.explicit_robots = setup.scenario.explicit_robots;
    Ok(s)
}

/// Freezes `s` into `<out>/scenario-e<epoch>.toml` for the controller of `epoch` (group `g`),
/// run by `program`. Without `[[controllers]]` the program is the file's `[controller]
/// command` too (as before groups); with them the file keeps each group's own and the
/// program travels in the launch.
pub fn freeze(
    setup: &RunSetup,
    epoch: u32,
    g: usize,
    s: &ResolvedScenario,
    program: ControllerProgram,
) -> Result<EpochLaunch, EpochScenarioError> {
    let mut s = s.clone();
    if !s.explicit_groups {
        s.controller_program = program.clone();
    }
    let file = setup.out_dir.join(format!("scenario-e{epoch}.toml"));
    let text = scenario::freeze::to_toml(&s)?;
    let sha256 =
        scenario::freeze::write(&file, &text).map_err(|source| EpochScenarioError::Write {
            path: file.clone(),
            source,
        })?;
    Ok(EpochLaunch {
        group: g,
        path: file,
        sha256,
        program,
    })
}
