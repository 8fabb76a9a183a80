use fleet_api::Fleet;
use fleet_protocol::scenario::{self, Overrides, Pose};
use fleet_protocol::wire::{RobotState, TaskPhase, TaskStatus};

use super::RobotTask;
use crate::laws::unicycle::step;
use crate::laws::Command;

fn scenario(robots: &str) -> Fleet {
    let text = format!("[scenario]\nduration = 60.0\n[world]\nsize = [30.0, 30.0]\n{robots}");
    Fleet::of(&scenario::parse(&text, "test", "test", &Overrides::default()).unwrap())
}

fn at(x: f64, y: f64, theta: f64) -> RobotState {
    RobotState {
        x,
        y,
        theta,
        ..Default::default()
    }
}

/// Runs a task on the ideal unicycle at the control rate; returns the final pose, whether it
/// finished, the largest tracking error and the phases seen.
fn drive(task: &mut RobotTask, start: Pose, seconds: f64) -> (Pose, bool, f64, Vec<u32>) {
    let dt = 0.02;
    let mut pose = start;
    let mut v = 0.0;
    let (mut worst, mut phases) = (0.0f64, Vec::new());
    for tick in 0..(seconds / dt) as u64 {
        let state = RobotState {
            x: pose.x,
            y: pose.y,
            theta: pose.theta,
            v,
            ..Default::default()
        };
        let cmd = task.update(&state, tick);
        assert!(cmd.v.is_finite() && cmd.omega.is_finite());
        assert!(
            cmd.v.abs() <= 0.5 + 1e-9 && cmd.omega.abs() <= 1.0 + 1e-9,
            "{cmd:?}"
        );
        if phases.last() != Some(&cmd.phase) {
            phases.push(cmd.phase);
        }
        if TaskPhase::from_wire(cmd.phase) == Some(TaskPhase::Tracking) {
            worst = worst.max(cmd.tracking_error);
        }
        if TaskStatus::from_wire(cmd.task_status) == Some(TaskStatus::Done) {
            return (pose, true, worst, phases);
        }
        pose = step(pose, Command::new(cmd.v, cmd.omega), dt);
        v = cmd.v;
    }
    (pose, false, worst, phases)
}

#[test]
fn parked_latch_has_hysteresis_and_re_engages() {
    let s = scenario("[[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [1.0, 0.0, 0.0]\n");
    let mut t = RobotTask::new(&s.robots[0], &s).unwrap();
    assert_eq!(
        t.update(&at(0.0, 0.0, 0.0), 0).task_status,
        TaskStatus::Active as u32
    );
    let c = t.update(&at(0.99, 0.0, 0.0), 1);
    assert_eq!(
        (c.v, c.omega, c.task_status),
        (0.0, 0.0, TaskStatus::Done as u32)
    );
    assert_eq!(
        t.update(&at(0.93, 0.0, 0.0), 2).task_status,
        TaskStatus::Done as u32,
        "a nudge keeps it parked"
    );
    let c = t.update(&at(0.5, 0.0, 0.0), 3);
    assert_eq!(
        c.task_status,
        TaskStatus::Active as u32,
        "pushed out, it re-engages"
    );
    assert!(c.v > 0.0);
}

#[test]
fn a_non_finite_state_stops_the_robot() {
    let s = scenario("[[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [1.0, 0.0, 0.0]\n");
    let mut t = RobotTask::new(&s.robots[0], &s).unwrap();
    let c = t.update(&at(f64::NAN, 0.0, 0.0), 0);
    assert_eq!((c.v, c.omega), (0.0, 0.0));
}

#[test]
fn the_course_trajectory_is_tracked_then_parked() {
    let s = scenario(
        "[[robots]]\nstart = [0.0, 0.0, -1.5708]\n\
         trajectory = { goal = [5.0, 5.0, -1.5708], duration = 15.0, start-speed = 0.5, goal-speed = 0.5 }\n",
    );
    let mut t = RobotTask::new(&s.robots[0], &s).unwrap();
    let (end, done, worst, phases) = drive(&mut t, s.robots[0].start, 60.0);
    assert!(done, "not parked: {end:?}");
    assert!(
        worst < 0.05,
        "tracking error up to {worst} m on the ideal unicycle"
    );
    assert_eq!(
        phases,
        [TaskPhase::Tracking as u32, TaskPhase::Parking as u32]
    );
    assert!((end.x - 5.0).hypot(end.y - 5.0) < 0.05);
}

#[test]
fn paths_are_tracked_by_either_tracker() {
    for tracker in ["flatness", "pure-pursuit"] {
        for park in ["", ", park = [0.0, 0.0, 0.0]"] {
            let s = scenario(&format!(
                "[[robots]]\nstart = [0.0, 0.0, 0.0]\npath = {{ waypoints = [[2.0, 0.0], [4.0, 2.0], [2.0, 4.0], [0.0, 2.0]], \
                 speed = 0.4, tracker = \"{tracker}\"{park} }}\n"
            ));
            let mut t = RobotTask::new(&s.robots[0], &s).unwrap();
            let (end, done, worst, _) = drive(&mut t, Pose::new(0.0, 0.0, 0.0), 90.0);
            assert!(done, "{tracker} {park}: not done at {end:?}");
            assert!(worst < 0.1, "{tracker}: error up to {worst}");
            let goal = if park.is_empty() {
                (0.0, 2.0)
            } else {
                (0.0, 0.0)
            };
            assert!(
                (end.x - goal.0).hypot(end.y - goal.1) < 0.1,
                "{tracker} {park}: ended at {end:?}"
            );
        }
    }
}

#[test]
fn a_thawed_task_continues_exactly_like_the_frozen_one() {
    let s = scenario(
        "[[robots]]\nstart = [0.0, 0.0, 0.0]\npath = { waypoints = [[3.0, 1.0], [5.0, -1.0]], tracker = \"flatness\" }\n\
         [[robots]]\nstart = [0.0, 3.0, 0.0]\npath = { waypoints = [[3.0, 4.0], [5.0, 2.0]], tracker = \"pure-pursuit\" }\n",
    );
    for spec in &s.robots {
        let mut old = RobotTask::new(spec, &s).unwrap();
        let mut pose = Pose::new(spec.start.x, spec.start.y, spec.start.theta + 0.2);
        for tick in 0..150 {
            let c = old.update(&at(pose.x, pose.y, pose.theta), tick);
            pose = step(pose, Command::new(c.v, c.omega), 0.02);
        }
        // A standby that saw only the last few ticks, then thaws the old one's state.
        let mut new = RobotTask::new(spec, &s).unwrap();
        new.update(&at(pose.x, pose.y, pose.theta), 149);
        new.thaw(&old.freeze());
        for tick in 150..400 {
            let state = at(pose.x, pose.y, pose.theta);
            let (a, b) = (old.update(&state, tick), new.update(&state, tick));
            assert_eq!(
                a.v.to_bits(),
                b.v.to_bits(),
                "robot {} tick {tick}",
                spec.id
            );
            assert_eq!(a.omega.to_bits(), b.omega.to_bits());
            pose = step(pose, Command::new(a.v, a.omega), 0.02);
        }
    }
}
