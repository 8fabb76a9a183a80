//! A group whose host finds its controller's failures itself and starts the next controller
//! when it is ready (a remote group's join): the core still decides the epochs, the
//! restarts under `[supervision]`, the detach, the standby, and the give-up.

use super::{Action, Failure, GiveUp, GroupCore};

/// What the group's host is to start, now that it is ready.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostStart {
    /// The group's first controller, under its first epoch.
    First,
    /// Restart number `restart`, like the epoch that went down.
    Restart { like: u32, restart: u32 },
    /// `[supervision]` allows no more restarts: the run ends.
    NoMore,
}

impl GroupCore {
    /// The group's host is ready to run a controller (a join connected, or the one there
    /// waits after its controller exited).
    pub fn host_ready(&mut self) -> HostStart {
        if self.failed_epoch == 0 {
            return HostStart::First;
        }
        if !self.may_restart() {
            return HostStart::NoMore;
        }
        self.restarts += 1;
        HostStart::Restart {
            like: self.failed_epoch,
            restart: self.restarts,
        }
    }

    /// The controller in charge on the group's host is down (`epoch`, or `None`: whichever
    /// is in charge): a swap in flight loses its old controller, the group is detached while
    /// another drives, and the run ends if no restart is left. An older epoch's word is
    /// nothing.
    pub fn host_down(&mut self, epoch: Option<u32>, others_drive: bool) -> Vec<Action> {
        let active = self.active;
        if active == 0 || epoch.is_some_and(|e| e != active) {
            return Vec::new();
        }
        let mut out = Vec::new();
        if let Some(sb) = self.standby.take() {
            out.push(Action::StandbyAbandoned {
                epoch: sb.epoch,
                role: sb.role,
                active,
            });
        }
        self.active = 0;
        self.failed_epoch = active;
        out.push(Action::ControllerFailed {
            epoch: active,
            failure: Failure::Died,
            restarted: false,
        });
        if others_drive {
            out.push(Action::Detach { epoch: active });
        }
        if !self.may_restart() {
            out.push(Action::GiveUp(GiveUp::ActiveFailed));
        }
        out
    }
}
