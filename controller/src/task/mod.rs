//! The per-robot task runner: which law drives a robot at each tick, whether its task is done,
//! and the controller state a live swap hands over.
//!
//! A task is parking ([`park::Parking`]) or tracking a reference and then parking
//! ([`track::Tracking`]). The reference is computed once, when the runner is built at start-up
//! ([`fleet_protocol::reference`], where the manager checks it before a run); per tick only
//! the laws run. The reference's time is the control tick's:
//! tick × control period, from the first tick of the run, so two controllers that see the same
//! tick agree on it.

pub mod park;
pub mod snapshot;
pub mod track;

use fleet_api::fleet::{Fleet, RobotSpec, Task};
pub use fleet_protocol::reference::ReferenceError;
use fleet_protocol::wire::{RobotCommand, RobotState, TaskPhase};

pub use snapshot::TaskSnapshot;

#[derive(Debug, Clone)]
pub enum RobotTask {
    Park(park::Parking),
    Track(Box<track::Tracking>),
}

impl RobotTask {
    /// The runner of `spec`'s task, with its reference computed.
    pub fn new(spec: &RobotSpec, fleet: &Fleet) -> Result<Self, ReferenceError> {
        let parking = park::Parking::new(spec.task.final_goal(), spec, &fleet.parking);
        Ok(match &spec.task {
            Task::Park { .. } => RobotTask::Park(parking),
            _ => RobotTask::Track(Box::new(track::Tracking::new(spec, fleet, parking)?)),
        })
    }

    /// One control tick: the command for the measured state at `tick`.
    pub fn update(&mut self, state: &RobotState, tick: u64) -> RobotCommand {
        let pose = state.pose();
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            // A state we cannot use: stop, not done.
            return RobotCommand::parking(0.0, 0.0, false);
        }
        match self {
            RobotTask::Park(p) => {
                let (cmd, done) = p.update(pose);
                RobotCommand::parking(cmd.v, cmd.omega, done)
            }
            RobotTask::Track(t) => t.update(pose, tick),
        }
    }

    /// The state that is not a function of the state sample, frozen for a successor.
    pub fn freeze(&self) -> TaskSnapshot {
        match self {
            RobotTask::Park(p) => TaskSnapshot {
                phase: TaskPhase::Parking as u32,
                parked: u32::from(p.is_parked()),
                ..Default::default()
            },
            RobotTask::Track(t) => t.freeze(),
        }
    }

    /// Takes over a predecessor's frozen state.
    pub fn thaw(&mut self, s: &TaskSnapshot) {
        match self {
            RobotTask::Park(p) => p.set_parked(s.parked != 0),
            RobotTask::Track(t) => t.thaw(s),
        }
    }

    /// Rebuilds the state from the measured state, when no predecessor handed it over (it
    /// died): the tracker's V from the measured speed, path progress from the nearest point.
    pub fn rebuild(&mut self, state: &RobotState) {
        if let RobotTask::Track(t) = self {
            t.rebuild(state.pose(), state.v);
        }
    }
}

/// Every robot's task runner, references computed (and checked clear of walls and obstacles,
/// as the manager checked them before the run: [`fleet_protocol::reference::check_all`]).
pub fn build_tasks(fleet: &Fleet) -> Result<Vec<RobotTask>, ReferenceError> {
    fleet
        .robots
        .iter()
        .map(|r| RobotTask::new(r, fleet))
        .collect()
}

#[cfg(test)]
mod tests;
