//! The contact log: clearances against all pairs measured directly, and contact starts
//! through the real rapier world.

use fleet_protocol::scenario::{self, Overrides};
use fleet_protocol::wire::{RobotState, RobotStatus};
use rapier2d::parry::query::details::distance_cuboid_cuboid;
use rapier2d::prelude::{Pose, Vector};

use super::Contacts;
use crate::world::FleetWorld;

const FOOTPRINT: [f32; 2] = [0.4, 0.3];

/// A small deterministic generator (no crate needed for a test).
struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn sample(log: &mut Contacts, poses: &[Pose]) {
    log.poses.clear();
    log.poses.extend_from_slice(poses);
    log.sample_clearance();
}

fn brute_force(shapes: &[[f32; 2]], poses: &[Pose], best: &mut [f32]) {
    let cuboid =
        |[l, w]: [f32; 2]| rapier2d::parry::shape::Cuboid::new(Vector::new(l / 2.0, w / 2.0));
    for i in 0..poses.len() {
        for j in 0..poses.len() {
            if i != j {
                let d = distance_cuboid_cuboid(
                    &poses[i].inv_mul(&poses[j]),
                    &cuboid(shapes[i]),
                    &cuboid(shapes[j]),
                );
                best[i] = best[i].min(d);
            }
        }
    }
}

#[test]
fn clearance_of_two_robots_is_the_gap_between_their_footprints() {
    let mut log = Contacts::new([FOOTPRINT; 2]);
    // Nose to tail, 5 m between centres: 5 − 0.4.
    sample(
        &mut log,
        &[
            Pose::new(Vector::ZERO, 0.0),
            Pose::new(Vector::new(5.0, 0.0), 0.0),
        ],
    );
    assert!((log.min_clearance(0).unwrap() - 4.6).abs() < 1e-5);
    assert!((log.min_clearance(1).unwrap() - 4.6).abs() < 1e-5);
    // The second turned across: 5 − 0.2 − 0.15. A later, larger gap does not raise it.
    let across = Pose::new(Vector::new(5.0, 0.0), std::f32::consts::FRAC_PI_2);
    sample(&mut log, &[Pose::new(Vector::ZERO, 0.0), across]);
    assert!((log.min_clearance(0).unwrap() - 4.6).abs() < 1e-5);
    let mut log = Contacts::new([FOOTPRINT; 2]);
    sample(&mut log, &[Pose::new(Vector::ZERO, 0.0), across]);
    assert!((log.min_clearance(1).unwrap() - 4.65).abs() < 1e-5);
    sample(
        &mut log,
        &[
            Pose::new(Vector::ZERO, 0.0),
            Pose::new(Vector::new(50.0, 0.0), 0.0),
        ],
    );
    assert!((log.min_clearance(1).unwrap() - 4.65).abs() < 1e-5);
    assert_eq!((log.total(), log.collisions(0)), (0, 0));
}

#[test]
fn a_fleet_of_one_has_no_clearance() {
    let mut log = Contacts::new([FOOTPRINT]);
    sample(&mut log, &[Pose::new(Vector::ZERO, 0.0)]);
    assert_eq!(log.min_clearance(0), None);
}

/// Samples a fleet of mixed footprints (a dense cluster, a far straggler, overlapping pairs)
/// moving by up to `step` (m) and `turn` (rad) a sample, against all pairs measured directly;
/// returns how many samples the neighbour lists answered without a grid search.
fn against_all_pairs(step: f32, turn: f32, samples: usize) -> usize {
    let mut rng = Lcg(12);
    let n = 300;
    let shapes: Vec<[f32; 2]> = (0..n)
        .map(|i| if i % 3 == 0 { [0.9, 0.5] } else { FOOTPRINT })
        .collect();
    let mut poses: Vec<Pose> = (0..n)
        .map(|i| {
            let spread = if i % 50 == 0 { 200.0 } else { 20.0 };
            Pose::new(
                Vector::new(rng.unit() * spread, rng.unit() * spread * 0.3),
                rng.unit() * 6.3,
            )
        })
        .collect();
    let mut log = Contacts::new(shapes.iter().copied());
    let mut expected = vec![f32::INFINITY; n];
    let mut from_lists = 0;
    for _ in 0..samples {
        sample(&mut log, &poses);
        if log.neighbours.poses != poses {
            from_lists += 1;
        }
        brute_force(&shapes, &poses, &mut expected);
        for (i, &want) in expected.iter().enumerate() {
            let got = log.min_clearance(i).unwrap() as f32;
            // Resolved to RESOLUTION above the true one; f32 rounding below.
            assert!(
                got - want <= super::RESOLUTION + 1e-5 && want - got <= 1e-5 * want.max(1.0),
                "robot {i}: grid {got}, all pairs {want}"
            );
        }
        for p in &mut poses {
            let moved = Vector::new(rng.unit() - 0.5, rng.unit() - 0.5) * (2.0 * step);
            let turned = (rng.unit() - 0.5) * 2.0 * turn;
            *p = Pose::new(p.translation + moved, p.rotation.angle() + turned);
        }
    }
    assert!(expected.contains(&0.0), "no overlap was tried");
    from_lists
}

#[test]
fn grid_clearances_equal_all_pairs_over_a_moving_fleet() {
    // Half a metre a sample: every sample searches the grid.
    assert_eq!(against_all_pairs(0.5, 0.5, 20), 0);
}

#[test]
fn neighbour_list_clearances_equal_all_pairs_while_robots_move_little() {
    // 5 mm and 0.01 rad a sample: the lists answer most samples, and must miss nothing.
    let from_lists = against_all_pairs(0.005, 0.01, 60);
    assert!(
        from_lists >= 30,
        "the lists answered {from_lists} of 60 samples"
    );
}

#[test]
fn robots_on_one_spot_or_broken_poses_do_not_panic() {
    let mut log = Contacts::new([FOOTPRINT; 3]);
    let nan = Pose::new(Vector::new(f32::NAN, f32::INFINITY), 0.0);
    sample(&mut log, &[Pose::new(Vector::ZERO, 0.0); 3]);
    assert_eq!(log.min_clearance(2), Some(0.0));
    let mut log = Contacts::new([FOOTPRINT; 3]);
    sample(&mut log, &[nan, nan, Pose::new(Vector::ZERO, 0.0)]);
    let mut log = Contacts::new([FOOTPRINT; 2]);
    sample(&mut log, &[nan, nan]);
}

/// Two robots 4 m apart on the x axis facing each other, in a 40 m arena.
fn facing_pair() -> FleetWorld {
    let text = "[scenario]\nduration = 30.0\n[world]\nsize = [40.0, 40.0]\n\
                [[robots]]\nstart = [-2.0, 0.0, 0.0]\npark = [5.0, 0.0, 0.0]\n\
                [[robots]]\nstart = [2.0, 0.0, 3.14159265]\npark = [-5.0, 0.0, 3.14159265]\n";
    FleetWorld::new(&scenario::parse(text, "test", "test", &Overrides::default()).unwrap())
}

fn run(w: &mut FleetWorld, seconds: f64) {
    let mut states = [RobotState::default(); 2];
    for step in 0..(seconds * 200.0) as usize {
        w.step();
        if step % 2 == 1 {
            w.read_states(&mut states, &[false, false]);
            w.sample_clearances();
        }
    }
}

#[test]
fn robots_driven_into_each_other_collide_once_however_long_they_push() {
    let mut w = facing_pair();
    run(&mut w, 0.5);
    let c = w.contacts();
    assert_eq!(c.total(), 0);
    let gap = c.min_clearance(0).unwrap();
    assert!((3.55..3.61).contains(&gap), "clearance before moving {gap}");
    w.set_command(0, 0.5, 0.0);
    w.set_command(1, 0.5, 0.0);
    run(&mut w, 8.0); // they meet after ≈ 3.6 s and keep pushing
    let c = w.contacts();
    assert_eq!(c.total(), 1, "one pair began touching once");
    assert_eq!((c.collisions(0), c.collisions(1)), (1, 1));
    assert_eq!(
        (c.min_clearance(0), c.min_clearance(1)),
        (Some(0.0), Some(0.0))
    );
    // Backing apart and driving in again is a second start.
    w.set_command(0, -0.5, 0.0);
    w.set_command(1, -0.5, 0.0);
    run(&mut w, 2.0);
    w.set_command(0, 0.5, 0.0);
    w.set_command(1, 0.5, 0.0);
    run(&mut w, 4.0);
    assert_eq!(w.contacts().total(), 2);
    assert_eq!(w.contacts().collisions(1), 2);
}

#[test]
fn a_wall_is_not_a_collision() {
    let mut w = facing_pair();
    // Both back away from each other into the walls at x = ±20.
    w.set_command(0, -0.5, 0.0);
    w.set_command(1, -0.5, 0.0);
    run(&mut w, 45.0);
    let c = w.contacts();
    assert_eq!(c.total(), 0);
    let gap = c.min_clearance(0).unwrap();
    assert!((3.55..3.61).contains(&gap), "{gap}");
}

#[test]
fn a_near_miss_inside_rapiers_prediction_distance_is_not_a_collision() {
    // Two robots pass each other on parallel lanes 1 cm apart side to side (0.36 m wide
    // footprints, centres 0.37 m apart): rapier starts a contact, the footprints never touch.
    let text = "[scenario]\nduration = 30.0\n[world]\nsize = [40.0, 40.0]\n\
                [[robots]]\nstart = [-3.0, 0.0, 0.0]\npark = [5.0, 0.0, 0.0]\n\
                [[robots]]\nstart = [3.0, 0.37, 3.14159265]\npark = [-5.0, 0.37, 3.14159265]\n";
    let mut w =
        FleetWorld::new(&scenario::parse(text, "test", "test", &Overrides::default()).unwrap());
    w.set_command(0, 0.5, 0.0);
    w.set_command(1, 0.5, 0.0);
    let mut states = [RobotState::default(); 2];
    let mut rapier_contact = false;
    for step in 0..(14.0 * 200.0) as usize {
        w.step();
        rapier_contact |= !w.contacts.near.is_empty();
        if step % 2 == 1 {
            w.read_states(&mut states, &[false, false]);
            w.sample_clearances();
        }
    }
    assert!(
        rapier_contact,
        "rapier never started a contact: the test proves nothing"
    );
    assert!(
        states[0].x > 2.0 && states[1].x < -2.0,
        "they did not pass: {states:?}"
    );
    let c = w.contacts();
    assert_eq!(c.total(), 0);
    let gap = c.min_clearance(0).unwrap();
    assert!((0.005..0.015).contains(&gap), "clearance {gap}");
}

/// Robot `i`'s status after a read-out.
fn status(w: &FleetWorld, i: usize) -> u32 {
    let mut states = [RobotState::default(); 2];
    w.read_states(&mut states, &[false, false]);
    states[i].status
}

#[test]
fn a_robot_is_colliding_only_while_its_footprint_touches() {
    // Side by side and still, 1 cm apart (0.36 m wide footprints, centres 0.37 m apart):
    // inside rapier's prediction distance, so rapier holds an active contact.
    let text = "[scenario]\nduration = 30.0\n[world]\nsize = [40.0, 40.0]\n\
                [[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [0.0, 0.0, 0.0]\n\
                [[robots]]\nstart = [0.0, 0.37, 0.0]\npark = [0.0, 0.37, 0.0]\n";
    let mut w =
        FleetWorld::new(&scenario::parse(text, "test", "test", &Overrides::default()).unwrap());
    run(&mut w, 0.5);
    let active = (w.world.narrow_phase)
        .contact_pairs_with(w.robots[0].collider)
        .any(|p| p.has_any_active_contact());
    assert!(
        active,
        "rapier holds no active contact: the test proves nothing"
    );
    let ok = RobotStatus::Ok as u32;
    assert_eq!((status(&w, 0), status(&w, 1)), (ok, ok), "1 cm apart");
    // Driven into each other: both touch from the step the collision is counted (and stall
    // later, pushing).
    let mut w = facing_pair();
    w.set_command(0, 0.5, 0.0);
    w.set_command(1, 0.5, 0.0);
    for _ in 0..10 * 200 {
        if w.contacts().total() > 0 {
            break;
        }
        w.step();
    }
    assert_eq!(w.contacts().total(), 1, "they never met");
    let colliding = RobotStatus::Colliding as u32;
    assert_eq!((status(&w, 0), status(&w, 1)), (colliding, colliding));
}

#[test]
fn reporting_contacts_does_not_change_the_physics() {
    // The same head-on push with rapier's collision events on (as the sim runs) and off: the
    // bodies end bit for bit where they do.
    let poses = |events: bool| {
        let mut w = facing_pair();
        if !events {
            let handles: Vec<_> = w.robots.iter().map(|r| r.collider).collect();
            for h in handles {
                w.world.colliders[h].set_active_events(rapier2d::prelude::ActiveEvents::empty());
            }
        }
        w.set_command(0, 0.5, 0.0);
        w.set_command(1, 0.4, 0.05);
        run(&mut w, 8.0);
        let total = w.contacts().total();
        let mut s = [RobotState::default(); 2];
        w.read_states(&mut s, &[false, false]);
        (
            s.map(|r| [r.x, r.y, r.theta, r.v, r.omega].map(f64::to_bits)),
            total,
        )
    };
    let (with, counted) = poses(true);
    let (without, uncounted) = poses(false);
    assert_eq!((counted, uncounted), (1, 0), "events on and off");
    assert_eq!(with, without);
}
