//! The direct ORCA solve (`fleet_controller::avoidance`) beside `dodgy_2d` 0.5's
//! `Agent::compute_avoiding_velocity` on the classic cases (ARCHITECTURE.md, "Avoidance":
//! why the direct one is used). Where the current velocities are on a collision course (inside
//! the velocity obstacle) both give the same velocity, to f32's precision; where they are not,
//! dodgy_2d takes all of the avoidance on itself (`u` with responsibility 1 outside the
//! velocity obstacle), which lets both robots of a pair use up the same margin.

use std::borrow::Cow;

use fleet_controller::avoidance::lp::{self, V2};
use fleet_controller::avoidance::orca::{self, Body};

const HORIZON: f64 = 2.0;
const DT: f64 = 0.02;
const R: f64 = 0.32;
const V_MAX: f64 = 0.5;

fn body(p: [f64; 2], v: [f64; 2]) -> Body {
    Body {
        position: V2::new(p[0], p[1]),
        velocity: V2::new(v[0], v[1]),
    }
}

fn direct(me: &Body, others: &[Body], wanted: V2) -> V2 {
    let lines: Vec<_> = others
        .iter()
        .map(|o| orca::neighbour_line(me, o, 2.0 * R, 0.5, HORIZON, DT, V2::x()))
        .collect();
    lp::solve(&lines, 0, V_MAX, wanted, &mut Vec::new())
}

fn dodgy(me: &Body, others: &[Body], wanted: V2) -> V2 {
    let agent = |b: &Body| dodgy_2d::Agent {
        position: dodgy_2d::Vec2::new(b.position.x as f32, b.position.y as f32),
        velocity: dodgy_2d::Vec2::new(b.velocity.x as f32, b.velocity.y as f32),
        radius: R as f32,
        avoidance_responsibility: 1.0,
    };
    let neighbours: Vec<Cow<dodgy_2d::Agent>> =
        others.iter().map(|o| Cow::Owned(agent(o))).collect();
    let options = dodgy_2d::AvoidanceOptions {
        obstacle_margin: 0.0,
        time_horizon: HORIZON as f32,
        obstacle_time_horizon: 1.0,
    };
    let v = agent(me).compute_avoiding_velocity(
        &neighbours,
        &[],
        dodgy_2d::Vec2::new(wanted.x as f32, wanted.y as f32),
        V_MAX as f32,
        DT as f32,
        &options,
    );
    V2::new(v.x as f64, v.y as f64)
}

fn agree(me: Body, others: &[Body], wanted: [f64; 2]) -> V2 {
    let wanted = V2::new(wanted[0], wanted[1]);
    let (a, b) = (direct(&me, others, wanted), dodgy(&me, others, wanted));
    assert!((a - b).norm() < 1e-4, "direct {a:?} dodgy {b:?}");
    a
}

#[test]
fn head_on_the_same_turn_mirrored() {
    // Dead on: the tie between the cone's two legs. The direct solve takes the right one
    // (everyone passes on the right, the fleet's side rule); dodgy_2d the left one
    // (`signum(0.0)` is 1): the same velocity mirrored.
    let me = body([-1.0, 0.0], [0.5, 0.0]);
    let other = [body([1.0, 0.0], [-0.5, 0.0])];
    let wanted = V2::new(0.5, 0.0);
    let (a, b) = (direct(&me, &other, wanted), dodgy(&me, &other, wanted));
    assert!(
        a.y < 0.0 && (a - V2::new(b.x, -b.y)).norm() < 1e-4,
        "direct {a:?} dodgy {b:?}"
    );
    // Off the tie by a millimetre, they agree.
    let me = body([-1.0, -0.001], [0.5, 0.0]);
    agree(me, &other, [0.5, 0.0]);
}

#[test]
fn crossing_alike() {
    agree(
        body([-1.5, 0.0], [0.5, 0.0]),
        &[body([0.0, -1.5], [0.0, 0.5])],
        [0.5, 0.0],
    );
}

#[test]
fn overtaking_alike() {
    agree(
        body([-1.0, 0.0], [0.5, 0.0]),
        &[body([0.0, 0.0], [0.1, 0.0])],
        [0.5, 0.0],
    );
}

#[test]
fn three_at_once_alike() {
    agree(
        body([0.0, 0.0], [0.4, 0.1]),
        &[
            body([1.2, 0.2], [-0.3, 0.0]),
            body([0.5, -1.0], [0.0, 0.4]),
            body([0.8, 0.9], [-0.2, -0.3]),
        ],
        [0.5, 0.0],
    );
}

#[test]
fn off_a_collision_course_dodgy_takes_all_the_margin() {
    // On courses 0.8 m apart (more than the 0.64 m of the two radii): the current velocities are
    // safe; the preferred one turns toward the other robot.
    let me = body([-1.0, 0.4], [0.5, 0.0]);
    let other = [body([1.0, -0.4], [-0.5, 0.0])];
    let wanted = V2::new(0.45, -0.2);
    let (a, b) = (direct(&me, &other, wanted), dodgy(&me, &other, wanted));
    // dodgy_2d lets this robot close the whole gap to the velocity obstacle's edge, and the
    // other robot (by symmetry) the same: together, a collision course.
    assert!((a - b).norm() > 1e-3, "direct {a:?} dodgy {b:?}");
    assert!(
        b.y < a.y,
        "dodgy turns further in: direct {a:?} dodgy {b:?}"
    );
}
