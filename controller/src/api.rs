//! Write your own fleet controller: implement [`Controller`], hand it to [`run`].
//!
//! [`run`] is the whole controller process: the standard arguments (`--domain`, `--epoch`,
//! `--group`, `--scenario`, `--scenario-sha256`, `--no-handover`, `--set`, each with its
//! `FLEET_*` environment variable), the iceoryx2 node and ports, the fleet description from
//! the wire, this epoch's settings, the state/command loop (epochs, standby, handover, end of
//! run), signals, cleanup and the exit code. A controller only computes commands:
//!
//! * [`Controller::step`] gets each tick (its number, the simulated time, the fleet, its
//!   [`GroupInfo`] and the measured states where they lie in shared memory) and fills the
//!   loaned command sample, one command per robot of its group, every element preset to a
//!   stop command (`v = ω = 0`, no reference, task active, phase parking). It is called only
//!   while this controller is in charge of its group.
//! * [`Controller::state_format`], [`freeze`](Controller::freeze) and
//!   [`thaw`](Controller::thaw): its own state as bytes, handed to its successor at a live swap
//!   (only to one of the same format name and version), so that the swap is bumpless.
//! * [`Controller::rebuild`]: taking over mid-run with no state handed over (a crash, another
//!   format): rebuild it from the measured state.
//!
//! The built-in controller is one implementation ([`crate::builtin`]).
//!
//! Controller groups: a scenario's `[[controllers]]` split the fleet into groups, each driven
//! by its own controller process (`--group NAME`, `FLEET_GROUP`; without it, the
//! description's only group). A controller reads every robot's state (`tick.states`, the
//! whole fleet, by robot id) but commands only its group's robots: `commands[j]` drives
//! robot `tick.group.robots[j]`. Index through `tick.group.robots`
//! ([`Tick::group_states`]). Without `[[controllers]]` there is one group with every robot
//! (`robots = 0..n`), so a controller that indexes `0..n` is right there unchanged.

use std::fmt::Display;
use std::process::ExitCode;

pub use fleet_protocol::scenario::ResolvedScenario as Fleet;
pub use fleet_protocol::wire::{RobotCommand, RobotState, TaskPhase, TaskStatus};

/// The name and version of a controller's frozen state: a successor thaws it only if both
/// are the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateFormat {
    /// At most 64 bytes of UTF-8, no NUL.
    pub name: &'static str,
    pub version: u32,
}

/// One control tick.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// The control tick (0, 1, 2, …): its time is `tick / control-hz` from the run's start.
    pub tick: u64,
    /// Simulated time at this tick (s).
    pub time: f64,
    /// The fleet: every robot's start, task, goal and parameters, the world, the timing, and
    /// this epoch's controller settings.
    pub fleet: &'a Fleet,
    /// The measured state of every robot at this tick, in robot id order (the sample in
    /// shared memory), with the referee's verdict (`task_done`) and the task's reference at
    /// this tick as the sim computes it ([`RobotState::reference`]: pose, V, ω, dV/dt; a
    /// path's progress and nearest point, [`RobotState::path_point`]): the whole fleet, every
    /// group. Read in place, no copy.
    pub states: &'a [RobotState],
    /// This controller's group: `commands[j]` of [`Controller::step`] drives
    /// `states[group.robots[j]]`'s robot.
    pub group: &'a GroupInfo,
}

impl<'a> Tick<'a> {
    /// The robots of the group with their states, in the order of the command sample:
    /// `(id, state)` for `commands[j]`, j = 0, 1, ….
    pub fn group_states(&self) -> impl Iterator<Item = (usize, &'a RobotState)> + 'a {
        let states = self.states;
        self.group
            .robots
            .iter()
            .filter_map(move |&id| states.get(id).map(|s| (id, s)))
    }
}

/// The controller group a controller process drives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroupInfo {
    /// Its name (`[[controllers]] name`; `fleet` without `[[controllers]]`).
    pub name: String,
    /// Its index in [`Fleet::groups`] (the word of the state header's `active_epochs`).
    pub index: usize,
    /// The ids of the robots it commands, ascending: one command per robot, in this order.
    pub robots: Vec<usize>,
}

impl GroupInfo {
    /// Group `index` of `fleet`.
    pub fn of(fleet: &Fleet, index: usize) -> Self {
        let g = &fleet.groups[index];
        Self {
            name: g.name.clone(),
            index,
            robots: g.robots.clone(),
        }
    }

    /// One group of every robot of `fleet` (`robots = 0..n`), as a run without
    /// `[[controllers]]` has: for tests and benches that step a controller by hand.
    pub fn whole_fleet(fleet: &Fleet) -> Self {
        Self {
            name: fleet_protocol::scenario::DEFAULT_GROUP.to_owned(),
            index: 0,
            robots: (0..fleet.robots.len()).collect(),
        }
    }
}

/// What a controller is made from.
#[derive(Debug)]
pub struct Setup {
    /// The fleet from the sim's description, with this epoch's `[controller]` settings.
    pub fleet: Fleet,
    /// This controller's epoch (one counter for the whole run: group g's first is g + 1, so 1
    /// for the first controller of a run of one group).
    pub epoch: u32,
    /// The run's iceoryx2 domain.
    pub domain: String,
    /// The group this controller drives (`--group`): its robots are the ones it commands.
    pub group: GroupInfo,
}

/// A fleet controller.
pub trait Controller {
    /// One tick: fill `commands`, one per robot of the group: `commands[j]` drives robot
    /// `tick.group.robots[j]` (whose state is `tick.states[tick.group.robots[j]]`); each
    /// preset to a stop.
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]);

    /// The format of [`freeze`](Self::freeze)'s bytes; `None`: nothing to hand over.
    fn state_format(&self) -> Option<StateFormat> {
        None
    }

    /// This controller's own state as bytes, as of the last tick it stepped, for a successor
    /// of the same [`StateFormat`].
    fn freeze(&self) -> Vec<u8> {
        Vec::new()
    }

    /// Takes over a predecessor's frozen state (always of this controller's format and
    /// version); `false` if the bytes cannot be used, and then [`rebuild`](Self::rebuild) is
    /// called instead.
    fn thaw(&mut self, _bytes: &[u8]) -> bool {
        false
    }

    /// Taking over mid-run without a predecessor's state: rebuild it from the measured state
    /// of `tick` (the first tick this controller will step).
    fn rebuild(&mut self, _tick: &Tick) {}
}

/// Runs `make`'s controller as a fleet controller process named `name` (its `--help`, its
/// node, its messages), with the standard arguments; returns the exit code for `main`: 0,
/// 1 for a failed run, 2 for bad input (arguments, settings, an [`bad_input`] error of
/// `make`), 128 + the signal when SIGINT or SIGTERM ended it.
pub fn run<C: Controller>(name: &str, make: impl FnOnce(&Setup) -> anyhow::Result<C>) -> ExitCode {
    fleet_protocol::process::start("info");
    let args = crate::runtime::args::parse(name, &format!("{name}: a fleet controller"));
    crate::runtime::execute(name, &args, make)
}

/// An error that is the user's input's fault (a setting, a goal it cannot reach): the
/// process exits 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// `error` as a [`BadInput`], for `make` to return.
pub fn bad_input(error: impl Display) -> anyhow::Error {
    anyhow::Error::new(BadInput(error.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_states_are_the_groups_robots_in_command_order() {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml");
        let fleet = fleet_protocol::scenario::load(&demo, &Default::default()).unwrap();
        let states: Vec<RobotState> = (0..fleet.robots.len())
            .map(|i| RobotState {
                x: i as f64,
                ..Default::default()
            })
            .collect();
        let group = GroupInfo {
            name: "g".into(),
            index: 1,
            robots: vec![3, 7, 20],
        };
        let tick = Tick {
            tick: 0,
            time: 0.0,
            fleet: &fleet,
            states: &states,
            group: &group,
        };
        let seen: Vec<_> = tick.group_states().map(|(id, s)| (id, s.x)).collect();
        assert_eq!(seen, [(3, 3.0), (7, 7.0), (20, 20.0)]);
        let whole = GroupInfo::whole_fleet(&fleet);
        assert_eq!(whole.robots, (0..fleet.robots.len()).collect::<Vec<_>>());
    }
}
