//! One robot's answer as the sim understands it: the wire's words (`phase`, `task_status`) and
//! NaN "no value" markers decoded once, where a command sample comes in, so nothing further
//! in the sim looks at a wire word or tests a NaN.

use fleet_protocol::wire::{RobotCommand, TaskPhase, TaskStatus};

/// What a controller said about one robot beside its (V, ω), which the guard takes apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Said {
    /// The reference point it tracks (none while parking, or not finite).
    pub reference: Option<[f64; 2]>,
    /// Its tracking law is on (phase `Tracking`).
    pub tracking: bool,
    /// The distance to that reference while tracking (none otherwise, or not finite).
    pub tracking_error: Option<f64>,
    /// The reference's duration after time scaling (none for a park task, or not positive).
    pub reference_duration: Option<f64>,
    /// It says the task is done (its own view: the referee decides).
    pub claims_done: bool,
}

impl Said {
    pub fn decode(cmd: &RobotCommand) -> Self {
        let tracking = TaskPhase::from_wire(cmd.phase) == Some(TaskPhase::Tracking);
        let finite = |x: f64| x.is_finite().then_some(x);
        Self {
            reference: (cmd.ref_x.is_finite() && cmd.ref_y.is_finite())
                .then_some([cmd.ref_x, cmd.ref_y]),
            tracking,
            tracking_error: finite(cmd.tracking_error).filter(|_| tracking),
            reference_duration: finite(cmd.reference_duration).filter(|d| *d > 0.0),
            claims_done: TaskStatus::from_wire(cmd.task_status) == Some(TaskStatus::Done),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_and_wire_words_become_options_and_flags() {
        let park = Said::decode(&RobotCommand::parking(0.1, 0.0, true));
        assert_eq!(
            (
                park.reference,
                park.tracking,
                park.tracking_error,
                park.claims_done
            ),
            (None, false, None, true)
        );
        let track = Said::decode(&RobotCommand {
            ref_x: 1.0,
            ref_y: 2.0,
            tracking_error: 0.25,
            reference_duration: 8.0,
            phase: TaskPhase::Tracking as u32,
            ..RobotCommand::parking(0.0, 0.0, false)
        });
        assert_eq!(track.reference, Some([1.0, 2.0]));
        assert_eq!(track.tracking_error, Some(0.25));
        assert_eq!(track.reference_duration, Some(8.0));
        assert!(track.tracking && !track.claims_done);
        let odd = Said::decode(&RobotCommand {
            task_status: 77,
            phase: 99,
            tracking_error: 0.5,
            ..RobotCommand::parking(0.0, 0.0, false)
        });
        assert!(!odd.tracking && !odd.claims_done && odd.tracking_error.is_none());
    }
}
