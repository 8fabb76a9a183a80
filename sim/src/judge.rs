//! The referee in the sim: every state sample carries its verdict on each robot (task done or
//! not), judged from the measured state and the tolerances of the scenario as resolved at
//! start ([`fleet_protocol::referee`]), the same for every controller. The run's task tracking
//! (all done, done times, the status's robots done) follows these verdicts, never a
//! controller's own `task_status`.

use fleet_protocol::referee::{Goal, Referee};
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::RobotState;

use crate::record::TaskTracker;

pub struct Judge {
    referee: Referee,
    /// Each robot's goal, computed once.
    goals: Vec<Goal>,
}

impl Judge {
    pub fn new(s: &ResolvedScenario) -> Self {
        Self {
            referee: Referee::of(s),
            goals: s.robots.iter().map(Goal::of).collect(),
        }
    }

    /// Judges every robot in `states`, measured at simulated time `t`: fills each state's
    /// `task_done` and notes the verdicts in `tracker`.
    pub fn judge(&self, states: &mut [RobotState], t: f64, tracker: &mut TaskTracker) {
        for (i, (state, goal)) in states.iter_mut().zip(&self.goals).enumerate() {
            let done = self.referee.done(goal, state, t);
            state.task_done = u32::from(done);
            tracker.judge(i, done, t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_protocol::scenario::{self, Overrides};

    #[test]
    fn a_robot_parked_at_its_goal_and_at_rest_is_done_and_one_elsewhere_is_not() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml");
        let s = scenario::load(&path, &Overrides::default()).unwrap();
        let judge = Judge::new(&s);
        let mut states: Vec<RobotState> = s
            .robots
            .iter()
            .map(|r| {
                let g = r.task.final_goal();
                RobotState {
                    x: g.x,
                    y: g.y,
                    theta: g.theta,
                    ..Default::default()
                }
            })
            .collect();
        states[0].x += 1.0;
        states[1].v = 0.5;
        let mut tracker = TaskTracker::new(states.len());
        let late = s.duration;
        judge.judge(&mut states, late, &mut tracker);
        assert_eq!((states[0].task_done, states[1].task_done), (0, 0));
        assert!(states[2..].iter().all(|st| st.task_done == 1));
        assert_eq!(tracker.done_count(), states.len() - 2);
        assert_eq!(tracker.done_at(2), Some(late));
    }
}
