//! The fleet as a controller sees it ([`Fleet`]), and the types of its fields.
//!
//! A controller is told what it drives and in what world: the robots, their tasks and limits,
//! the world, the timing, the referee's tolerances, the groups and this epoch's settings. Not
//! what the manager does around it (supervision, scripted swaps, each group's program and
//! host, the remote settings): a controller that read those would depend on how it is run,
//! and the manager could not change them without breaking controllers. The field types are
//! `fleet-protocol`'s (re-exported here), so the fleet a controller sees is the one the sim
//! resolved, bit for bit.

use fleet_protocol::scenario::ResolvedScenario;

pub use fleet_protocol::referee::Referee;
pub use fleet_protocol::scenario::{
    AvoidanceSettings, Mode, Obstacle, ParkingSettings, Pose, RobotParams, RobotSpec, Task, Timing,
    Tracker, TrackingSettings, World, DEFAULT_GROUP,
};

/// A controller's view of the fleet: built from the sim's description with this epoch's
/// settings (`[controller]` of `--scenario`, `--set controller.*`). Non-exhaustive, so that
/// what a later scenario key gives controllers is a field more, not a break: read its fields,
/// make one with [`Fleet::of`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Fleet {
    /// The scenario's name.
    pub name: String,
    /// The run's seed: for a controller's own randomness, so that lockstep runs repeat.
    pub seed: u64,
    /// Simulated seconds the run lasts at most.
    pub duration: f64,
    /// Whether the run ends once the referee judges every task done.
    pub stop_when_done: bool,
    /// Rates, mode and watchdogs (`control_hz`, `control_dt()`, …).
    pub timing: Timing,
    /// The arena, its friction and its obstacles.
    pub world: World,
    /// Every robot, by id: its parameters and limits (`params.v_max`, `params.omega_max`),
    /// start pose and task (`task.final_goal()`).
    pub robots: Vec<RobotSpec>,
    /// This epoch's `[controller.parking]`: the parking law's gains and the tolerances this
    /// controller parks to (a swap's settings may change them; the referee's do not change).
    pub parking: ParkingSettings,
    /// This epoch's `[controller.tracking]`.
    pub tracking: TrackingSettings,
    /// This epoch's `[controller.avoidance]`.
    pub avoidance: AvoidanceSettings,
    /// The tolerances the sim's referee judges every task by (the run's, as resolved at
    /// start: the same for every controller and every epoch).
    pub referee: Referee,
    /// The controller groups, by index; every robot is in exactly one.
    pub groups: Vec<FleetGroup>,
}

/// A controller group, as every controller of the run sees it (non-exhaustive as [`Fleet`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct FleetGroup {
    /// `[[controllers]] name` ([`DEFAULT_GROUP`] without `[[controllers]]`).
    pub name: String,
    /// Its index in [`Fleet::groups`] (the word of the state header's `active_epochs`).
    pub index: usize,
    /// The robots it drives, ascending ids: its command samples hold one per robot, in order.
    pub robots: Vec<usize>,
    /// Whether its controller runs collision avoidance: a group that avoids treats the robots
    /// of groups that do not as non-cooperative. Its own group's is this epoch's setting.
    pub avoidance: bool,
}

impl Fleet {
    /// The controller's view of `scenario`, its referee the scenario's own tolerances (a
    /// controller process takes the referee from the description instead: the run's at
    /// start, whatever this epoch's settings).
    pub fn of(scenario: &ResolvedScenario) -> Self {
        let groups = scenario.groups.iter().enumerate();
        Self {
            name: scenario.name.clone(),
            seed: scenario.seed,
            duration: scenario.duration,
            stop_when_done: scenario.stop_when_done,
            timing: scenario.timing.clone(),
            world: scenario.world.clone(),
            robots: scenario.robots.clone(),
            parking: scenario.parking,
            tracking: scenario.tracking,
            avoidance: scenario.avoidance,
            referee: Referee::of(scenario),
            groups: groups
                .map(|(index, g)| FleetGroup {
                    name: g.name.clone(),
                    index,
                    robots: g.robots.clone(),
                    avoidance: g.avoidance,
                })
                .collect(),
        }
    }

    /// Each robot's group (an index into [`Fleet::groups`]), by robot id.
    pub fn group_of_robots(&self) -> Vec<usize> {
        let mut of = vec![0; self.robots.len()];
        for group in &self.groups {
            for &r in &group.robots {
                of[r] = group.index;
            }
        }
        of
    }

    /// The index of the group named `name`.
    pub fn group_index(&self, name: &str) -> Option<usize> {
        self.groups.iter().position(|g| g.name == name)
    }

    /// Control ticks in the whole duration (the last tick is at or after `duration`).
    pub fn total_ticks(&self) -> u64 {
        (self.duration * f64::from(self.timing.control_hz)).ceil() as u64
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use fleet_protocol::scenario::{self, Overrides};

    use super::*;

    fn demo_scenario(extra: &str) -> ResolvedScenario {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml");
        let text = std::fs::read_to_string(demo).unwrap() + extra;
        scenario::parse(&text, "test", "demo", &Overrides::default()).unwrap()
    }

    /// The demo fleet as a controller sees it.
    pub fn demo() -> Fleet {
        Fleet::of(&demo_scenario(""))
    }

    /// The view holds the scenario's robots, world, timing and settings as they are, and its
    /// groups with their index and avoidance; the methods agree with the scenario's own.
    #[test]
    fn the_view_is_the_scenarios_robots_world_timing_settings_and_groups() {
        let s = demo_scenario(
            "\n[[controllers]]\nname = \"careful\"\nrobots = [\"0-3\"]\n\
             settings = { \"controller.avoidance.enabled\" = true }\n\
             [[controllers]]\nname = \"careless\"\nrobots = \"rest\"\n",
        );
        let fleet = Fleet::of(&s);
        assert_eq!(
            (&fleet.robots, &fleet.world, &fleet.timing),
            (&s.robots, &s.world, &s.timing)
        );
        assert_eq!(
            (fleet.parking, fleet.tracking, fleet.avoidance),
            (s.parking, s.tracking, s.avoidance)
        );
        assert_eq!(fleet.referee, Referee::of(&s));
        assert_eq!((fleet.seed, fleet.duration), (s.seed, s.duration));
        let groups: Vec<_> = fleet
            .groups
            .iter()
            .map(|g| (g.name.as_str(), g.index, g.avoidance))
            .collect();
        assert_eq!(groups, [("careful", 0, true), ("careless", 1, false)]);
        assert_eq!(fleet.groups[1].robots, s.groups[1].robots);
        assert_eq!(fleet.group_of_robots(), s.group_of_robots());
        assert_eq!(fleet.group_index("careless"), Some(1));
        assert_eq!(fleet.total_ticks(), s.total_ticks());
    }
}
