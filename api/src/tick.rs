//! What a controller is given: [`Setup`] once, to be made from; [`Tick`] each control tick.

use crate::fleet::Fleet;
use crate::wire::RobotState;

/// One control tick.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// The control tick (0, 1, 2, …): its time is `tick / control-hz` from the run's start.
    pub tick: u64,
    /// Simulated time at this tick (s).
    pub time: f64,
    /// The fleet: every robot's start, task, goal and parameters, the world, the timing, the
    /// referee's tolerances, the groups and this epoch's controller settings.
    pub fleet: &'a Fleet,
    /// The measured state of every robot at this tick, in robot id order (the sample in
    /// shared memory), with the referee's verdict (`task_done`) and the task's reference at
    /// this tick as the sim computes it ([`RobotState::reference`]: pose, V, ω, dV/dt; a
    /// path's progress and nearest point, [`RobotState::path_point`]): the whole fleet, every
    /// group. Read in place, no copy.
    pub states: &'a [RobotState],
    /// This controller's group: `commands[j]` of [`Controller::step`] drives
    /// `states[group.robots[j]]`'s robot.
    ///
    /// [`Controller::step`]: crate::Controller::step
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_states_are_the_groups_robots_in_command_order() {
        let fleet = crate::fleet::tests::demo();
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
