//! The built-in controller — parking, flatness tracking, pure pursuit, per robot through
//! [`RobotTask`] — as one implementation of [`Controller`], with nothing the trait does not
//! offer. Its handover state is [`snapshot`]'s: format `fleet-builtin`, version 1.

use crate::api::{self, Controller, Fleet, RobotCommand, Setup, StateFormat, Tick};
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
}

impl Builtin {
    /// The task runners of `fleet`'s robots, references computed; a reference that cannot be
    /// built is bad input.
    pub fn new(fleet: &Fleet) -> anyhow::Result<Self> {
        Ok(Self {
            tasks: build_tasks(fleet).map_err(api::bad_input)?,
        })
    }

    /// [`Builtin::new`] for [`api::run`].
    pub fn make(setup: &Setup) -> anyhow::Result<Self> {
        Self::new(&setup.fleet)
    }
}

impl Controller for Builtin {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        for ((task, state), command) in self.tasks.iter_mut().zip(tick.states).zip(commands) {
            *command = task.update(state, tick.tick);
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
