use super::*;
use crate::scenario::{self, Overrides};

fn scenario(body: &str) -> ResolvedScenario {
    let text = format!("[scenario]\nduration = 60.0\n[world]\nsize = [20.0, 20.0]\n{body}");
    scenario::parse(&text, "test", "test", &Overrides::default()).unwrap()
}

#[test]
fn park_tasks_have_no_reference_and_tracking_tasks_one() {
    let s = scenario(
        "[[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [1.0, 0.0, 0.0]\n\
         [[robots]]\nstart = [0.0, 3.0, 0.0]\ntrajectory = { goal = [5.0, 5.0, 0.0], duration = 15.0 }\n\
         [[robots]]\nstart = [0.0, -3.0, 0.0]\npath = { waypoints = [[3.0, -2.0], [5.0, -4.0]] }\n",
    );
    assert!(build(&s.robots[0], &s).unwrap().is_none());
    for spec in &s.robots[1..] {
        let r = build(spec, &s)
            .unwrap()
            .expect("a tracking task has a reference");
        assert!(r.dt() <= REFERENCE_DT, "a grid step of {} s", r.dt());
        let end = spec.task.final_goal();
        assert!((r.last().x - end.x).hypot(r.last().y - end.y) < 1e-9);
    }
    check_all(&s).unwrap();
}

#[test]
fn a_reference_that_leaves_the_arena_names_its_robot() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/tests/bad-reference-leaves-arena.toml"
    );
    let s = scenario::load(std::path::Path::new(file), &Overrides::default()).unwrap();
    let e = check_all(&s).unwrap_err();
    assert_eq!(e.robot, 2);
    assert!(
        e.to_string()
            .starts_with("robot 2: cannot build its reference: the trajectory leaves the arena"),
        "{e}"
    );
}

#[test]
fn a_path_between_clear_waypoints_may_still_run_into_an_obstacle() {
    let s = scenario(
        "obstacles = [ { circle = { center = [0.0, 0.0], radius = 1.0 } } ]\n\
         [[robots]]\nstart = [-4.0, 0.0, 0.0]\npath = { waypoints = [[4.0, 0.0]] }\n",
    );
    let e = check_all(&s).unwrap_err();
    assert!(e.reason.contains("runs into world.obstacles[0]"), "{e}");
}

#[test]
fn acceleration_is_bounded_by_the_motors_or_the_ground() {
    let s = scenario("[[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [1.0, 0.0, 0.0]\n");
    let spec = &s.robots[0];
    let p = &spec.params;
    let motors = 2.0 * p.max_wheel_torque / (p.wheel_radius * p.mass);
    assert_eq!(max_acceleration(spec, 1e9), motors);
    assert_eq!(max_acceleration(spec, 1e-3), 1e-3 * GRAVITY);
}
