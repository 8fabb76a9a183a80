//! The built-in controller — parking, flatness tracking, pure pursuit, per robot through
//! [`RobotTask`] — as one implementation of [`Controller`], with nothing the trait does not
//! offer. Its handover state is [`snapshot`]'s: format `fleet-builtin`, version 1. With
//! `[controller.avoidance] enabled`, every task law's command goes through the avoidance
//! layer ([`Avoidance`]) before it is sent; the layer keeps no state, so the handover is the
//! same with it on or off.

use crate::api::{self, Controller, Fleet, RobotCommand, Setup, StateFormat, Tick};
use crate::avoidance::Avoidance;
use crate::laws::Command;
use crate::task::{build_tasks, snapshot, RobotTask, TaskSnapshot};

/// The built-in controller's state format.
pub const STATE_FORMAT: StateFormat = StateFormat {
    name: snapshot::FORMAT,
    version: snapshot::VERSION,
};

/// Every robot's task runner.
#[derive(Debug, Clone)]
pub struct Builtin {
    tasks: Vec<RobotTask>,
    /// The avoidance layer, when the fleet enables it; its buffers of preferred and safe
    /// commands.
    avoidance: Option<(Avoidance, Vec<Command>, Vec<Command>)>,
}

impl Builtin {
    /// The task runners of `fleet`'s robots, references computed; a reference that cannot be
    /// built is bad input.
    pub fn new(fleet: &Fleet) -> anyhow::Result<Self> {
        let avoidance = fleet.avoidance.enabled.then(|| {
            let n = fleet.robots.len();
            (
                Avoidance::for_fleet(fleet),
                vec![Command::ZERO; n],
                vec![Command::ZERO; n],
            )
        });
        Ok(Self {
            tasks: build_tasks(fleet).map_err(api::bad_input)?,
            avoidance,
        })
    }

    /// [`Builtin::new`] for [`api::run`].
    pub fn make(setup: &Setup) -> anyhow::Result<Self> {
        Self::new(&setup.fleet)
    }
}

impl Controller for Builtin {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        for ((task, state), command) in self.tasks.iter_mut().zip(tick.states).zip(&mut *commands) {
            *command = task.update(state, tick.tick);
        }
        if let Some((avoidance, preferred, safe)) = &mut self.avoidance {
            if tick.states.len() != preferred.len() || commands.len() != preferred.len() {
                return;
            }
            for (p, c) in preferred.iter_mut().zip(&*commands) {
                *p = Command::new(c.v, c.omega);
            }
            avoidance.apply(tick.states, preferred, safe);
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
        for (task, state) in self.tasks.iter_mut().zip(tick.states) {
            task.rebuild(state);
        }
    }
}
