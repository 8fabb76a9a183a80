//! A controller that drives exactly as the built-in one does but never says a task is done
//! (`task_status` always 0, active), for the referee tests: proves that the sim's referee, not
//! the controller, decides when a robot is done and when the run is all done.

use std::process::ExitCode;

use fleet_controller::api::{self, Controller, RobotCommand, TaskStatus, Tick};
use fleet_controller::builtin::Builtin;

struct Silent(Builtin);

impl Controller for Silent {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        self.0.step(tick, commands);
        for command in commands {
            command.task_status = TaskStatus::Active as u32;
        }
    }
}

fn main() -> ExitCode {
    api::run("silent-controller", |setup| {
        Ok(Silent(Builtin::make(setup)?))
    })
}
