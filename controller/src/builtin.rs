//! The built-in controller — parking, flatness tracking, pure pursuit, per robot through
//! [`RobotTask`] — as one implementation of [`Controller`], with nothing the trait does not
//! offer. It drives its controller group's robots (`commands[j]` for robot
//! `group.robots[j]`), reading the whole fleet's state. Its handover state is [`snapshot`]'s:
//! format `fleet-builtin`, version 1, one snapshot per robot of the group. With
//! `[controller.avoidance] enabled`, every task law's command goes through the avoidance
//! layer ([`Avoidance`]) before it is sent, every robot of the fleet a neighbour; the layer
//! keeps no state, so the handover is the same with it on or off.

use crate::avoidance::Avoidance;
use crate::laws::Command;
use crate::task::{snapshot, RobotTask, TaskSnapshot};
use fleet_api::{self as api, Controller, Fleet, RobotCommand, Setup, StateFormat, Tick};

/// The built-in controller's state format.
pub const STATE_FORMAT: StateFormat = StateFormat {
    name: snapshot::FORMAT,
    version: snapshot::VERSION,
};

/// The task runner of every robot of its group.
#[derive(Debug, Clone)]
pub struct Builtin {
    /// The ids of the robots it drives (its group's, ascending).
    robots: Vec<usize>,
    /// `tasks[j]` drives robot `robots[j]`.
    tasks: Vec<RobotTask>,
    /// The avoidance layer, when the fleet enables it; its buffers of preferred and safe
    /// commands (one per robot driven).
    avoidance: Option<(Avoidance, Vec<Command>, Vec<Command>)>,
}

impl Builtin {
    /// The task runners of every robot of `fleet` (one group of the whole fleet), references
    /// computed; a reference that cannot be built is bad input.
    pub fn new(fleet: &Fleet) -> anyhow::Result<Self> {
        Self::for_robots(fleet, (0..fleet.robots.len()).collect())
    }

    /// The task runners of `robots` (ids of `fleet`, a controller group's), references
    /// computed; a reference that cannot be built, or an id not in the fleet, is bad input.
    pub fn for_robots(fleet: &Fleet, robots: Vec<usize>) -> anyhow::Result<Self> {
        let tasks = robots
            .iter()
            .map(|&id| match fleet.robots.get(id) {
                Some(spec) => RobotTask::new(spec, fleet).map_err(api::bad_input),
                None => Err(api::bad_input(format!(
                    "robot {id}: the fleet has {} robots",
                    fleet.robots.len()
                ))),
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let avoidance = fleet.avoidance.enabled.then(|| {
            let n = robots.len();
            (
                Avoidance::for_fleet(fleet),
                vec![Command::ZERO; n],
                vec![Command::ZERO; n],
            )
        });
        Ok(Self {
            robots,
            tasks,
            avoidance,
        })
    }

    /// [`Builtin::for_robots`] of the setup's group, for [`api::run`].
    pub fn make(setup: &Setup) -> anyhow::Result<Self> {
        Self::for_robots(&setup.fleet, setup.group.robots.clone())
    }
}

impl Controller for Builtin {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        for ((task, &id), command) in self.tasks.iter_mut().zip(&self.robots).zip(&mut *commands) {
            if let Some(state) = tick.states.get(id) {
                *command = task.update(state, tick.tick);
            }
        }
        if let Some((avoidance, preferred, safe)) = &mut self.avoidance {
            if tick.states.len() != tick.fleet.robots.len() || commands.len() != preferred.len() {
                return;
            }
            for (p, c) in preferred.iter_mut().zip(&*commands) {
                *p = Command::new(c.v, c.omega);
            }
            avoidance.apply_to(tick.states, &self.robots, preferred, safe);
            for (c, s) in commands.iter_mut().zip(&*safe) {
                (c.v, c.omega) = (s.v, s.omega);
            }
        }
    }

    fn state_format(&self) -> Option<StateFormat> {
        Some(STATE_FORMAT)
    }

    fn freeze(&self) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(self.tasks.len() * snapshot::LEN);
        for task in &self.tasks {
            task.freeze().write(&mut bytes);
        }
        bytes
    }

    fn thaw(&mut self, bytes: &[u8]) -> bool {
        if bytes.len() != self.tasks.len() * snapshot::LEN {
            return false;
        }
        for (task, chunk) in self.tasks.iter_mut().zip(bytes.chunks_exact(snapshot::LEN)) {
            task.thaw(&TaskSnapshot::read(chunk).expect("a whole chunk"));
        }
        true
    }

    fn rebuild(&mut self, tick: &Tick) {
        for (task, &id) in self.tasks.iter_mut().zip(&self.robots) {
            if let Some(state) = tick.states.get(id) {
                task.rebuild(state);
            }
        }
    }
}
