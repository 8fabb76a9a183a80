//! The classic cases on ideal unicycles (no physics): head-on, crossing, overtaking, a static
//! obstacle, a parked neighbour beside the goal, and the circle; each robot's preferred
//! command is the parking law's.

use fleet_protocol::reference::Limits;
use fleet_protocol::scenario::{AvoidanceSettings, Obstacle, ParkingSettings, Pose, World};
use fleet_protocol::wire::RobotState;

use super::{Avoidance, RobotProfile, Statics, V2};
use crate::laws::parking::{parking_command, ParkingMode};
use crate::laws::{unicycle, Command};

const DT: f64 = 0.02;
/// The default footprint's circumscribed circle (0.40 m × 0.36 m).
const BODY: f64 = 0.2691;
const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
};
const GAINS: ParkingSettings = ParkingSettings {
    k1: 0.5,
    k2: 1.2,
    k3: 0.8,
    position_tolerance: 0.05,
    heading_tolerance: 0.1,
};

fn settings() -> AvoidanceSettings {
    AvoidanceSettings {
        enabled: true,
        ..AvoidanceSettings::DEFAULT
    }
}

struct Run {
    avoidance: Avoidance,
    poses: Vec<Pose>,
    goals: Vec<Pose>,
    states: Vec<RobotState>,
    /// Robots driven by a fixed command instead of the parking law.
    fixed: Vec<Option<Command>>,
    min_distance: f64,
}

impl Run {
    fn new(starts: &[Pose], goals: &[Pose], world: &World) -> Self {
        let robots = goals
            .iter()
            .map(|g| RobotProfile {
                radius: BODY + AvoidanceSettings::RADIUS_MARGIN,
                body: BODY,
                limits: LIMITS,
                goal: V2::new(g.x, g.y),
            })
            .collect();
        let states = starts
            .iter()
            .map(|p| RobotState {
                x: p.x,
                y: p.y,
                theta: p.theta,
                ..Default::default()
            })
            .collect();
        Self {
            avoidance: Avoidance::new(robots, Statics::of(world), settings(), DT),
            poses: starts.to_vec(),
            goals: goals.to_vec(),
            states,
            fixed: vec![None; starts.len()],
            min_distance: f64::INFINITY,
        }
    }

    /// Steps until every robot driven by the parking law has parked, or `seconds` pass;
    /// `true` if they all parked.
    // Several per-robot arrays indexed together.
    #[allow(clippy::needless_range_loop)]
    fn run(&mut self, seconds: f64) -> bool {
        let n = self.poses.len();
        let mut preferred = vec![Command::ZERO; n];
        let mut out = vec![Command::ZERO; n];
        for _ in 0..(seconds / DT) as usize {
            for i in 0..n {
                preferred[i] = match self.fixed[i] {
                    Some(c) => c,
                    None => {
                        let (c, mode) =
                            parking_command(self.poses[i], self.goals[i], &GAINS, &LIMITS);
                        self.states[i].task_done = u32::from(mode == ParkingMode::Parked);
                        c
                    }
                };
            }
            if (0..n).all(|i| self.fixed[i].is_some() || self.states[i].task_done != 0) {
                return true;
            }
            self.avoidance.apply(&self.states, &preferred, &mut out);
            for i in 0..n {
                self.poses[i] = unicycle::step(self.poses[i], out[i], DT);
                let s = &mut self.states[i];
                (s.x, s.y, s.theta, s.v, s.omega) = (
                    self.poses[i].x,
                    self.poses[i].y,
                    self.poses[i].theta,
                    out[i].v,
                    out[i].omega,
                );
            }
            for i in 0..n {
                for j in i + 1..n {
                    let d = (self.poses[i].x - self.poses[j].x)
                        .hypot(self.poses[i].y - self.poses[j].y);
                    self.min_distance = self.min_distance.min(d);
                }
            }
        }
        false
    }
}

fn open(size: f64) -> World {
    World {
        size: [size, size],
        friction: 0.8,
        obstacles: vec![],
    }
}

#[test]
fn a_safe_preferred_command_is_the_laws_bit_for_bit() {
    let starts = [Pose::new(-8.0, 0.0, 0.0), Pose::new(8.0, 3.0, 0.0)];
    let mut run = Run::new(&starts, &starts, &open(30.0));
    let preferred = [Command::new(0.4123, 0.1234), Command::new(-0.3, -0.77)];
    let mut out = [Command::ZERO; 2];
    run.avoidance.apply(&run.states, &preferred, &mut out);
    assert_eq!(out, preferred);
}

#[test]
fn head_on_both_pass_and_park() {
    let starts = [
        Pose::new(-4.0, 0.0, 0.0),
        Pose::new(4.0, 0.0, std::f64::consts::PI),
    ];
    let goals = [
        Pose::new(4.0, 0.0, 0.0),
        Pose::new(-4.0, 0.0, std::f64::consts::PI),
    ];
    let mut run = Run::new(&starts, &goals, &open(30.0));
    assert!(run.run(120.0), "{:?}", run.poses);
    assert!(run.min_distance > 2.0 * BODY, "{}", run.min_distance);
}

#[test]
fn crossing_at_right_angles_both_pass_and_park() {
    let h = std::f64::consts::FRAC_PI_2;
    let starts = [Pose::new(-4.0, 0.0, 0.0), Pose::new(0.0, -4.0, h)];
    let goals = [Pose::new(4.0, 0.0, 0.0), Pose::new(0.0, 4.0, h)];
    let mut run = Run::new(&starts, &goals, &open(30.0));
    assert!(run.run(120.0), "{:?}", run.poses);
    assert!(run.min_distance > 2.0 * BODY, "{}", run.min_distance);
}

#[test]
fn overtaking_a_slow_robot_in_the_same_lane() {
    let starts = [Pose::new(-6.0, 0.0, 0.0), Pose::new(-3.0, 0.0, 0.0)];
    let goals = [Pose::new(6.0, 0.0, 0.0), Pose::new(100.0, 0.0, 0.0)];
    let mut run = Run::new(&starts, &goals, &open(40.0));
    run.fixed[1] = Some(Command::new(0.1, 0.0));
    assert!(run.run(120.0), "{:?}", run.poses);
    assert!(run.min_distance > 2.0 * BODY, "{}", run.min_distance);
    assert!(run.poses[0].x > run.poses[1].x, "passed");
}

#[test]
fn a_static_obstacle_across_the_way_is_driven_around() {
    // Off the straight line by less than its radius. (Dead on the line, a local minimum: the
    // parking law steers back into it as fast as avoidance turns away; scenarios lay paths
    // around obstacles.)
    let world = World {
        obstacles: vec![Obstacle::Circle {
            center: [0.0, 0.3],
            radius: 0.5,
        }],
        ..open(30.0)
    };
    let mut run = Run::new(
        &[Pose::new(-4.0, 0.0, 0.0)],
        &[Pose::new(4.0, 0.0, 0.0)],
        &world,
    );
    let mut closest = f64::INFINITY;
    for _ in 0..600 {
        let parked = run.run(0.2);
        closest = closest.min(run.poses[0].x.hypot(run.poses[0].y - 0.3));
        if parked {
            break;
        }
    }
    assert!(run.run(0.1), "{:?}", run.poses);
    assert!(closest > 0.5 + BODY, "{closest}");
}

#[test]
fn a_goal_beside_a_parked_robot_is_still_reached() {
    // The parked robot stands 0.5 m ahead of the goal: less than the two avoidance radii.
    let starts = [Pose::new(-3.0, 0.0, 0.0), Pose::new(0.5, 0.0, 0.0)];
    let mut run = Run::new(&starts, &[Pose::new(0.0, 0.0, 0.0), starts[1]], &open(30.0));
    assert!(run.run(60.0), "{:?}", run.poses);
}

/// `n` robots on a circle of radius `r` sent to their antipodes: all park, none touches.
fn circle(n: usize, r: f64) {
    let (starts, goals): (Vec<Pose>, Vec<Pose>) = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            let inward = a + std::f64::consts::PI;
            (
                Pose::new(r * a.cos(), r * a.sin(), inward),
                Pose::new(-r * a.cos(), -r * a.sin(), inward),
            )
        })
        .unzip();
    let mut run = Run::new(&starts, &goals, &open(4.0 * r));
    assert!(run.run(400.0), "{:?}", run.poses);
    assert!(run.min_distance > 2.0 * BODY, "{}", run.min_distance);
}

#[test]
fn a_circle_of_robots_swapping_to_their_antipodes_all_park_untouched() {
    circle(16, 5.0);
}

#[test]
fn the_circle_of_configs_circle_toml_all_park_untouched() {
    circle(50, 10.0);
}

#[test]
fn the_same_sample_gives_the_same_commands() {
    let starts = [
        Pose::new(-1.0, 0.0, 0.0),
        Pose::new(1.0, 0.0, 3.0),
        Pose::new(0.0, 0.8, -1.0),
    ];
    let mut a = Run::new(&starts, &starts, &open(30.0));
    let mut b = Run::new(&starts, &starts, &open(30.0));
    let preferred = [
        Command::new(0.5, 0.0),
        Command::new(0.5, 0.2),
        Command::new(0.3, -0.4),
    ];
    let (mut x, mut y) = ([Command::ZERO; 3], [Command::ZERO; 3]);
    a.avoidance.apply(&a.states, &preferred, &mut x);
    a.avoidance.apply(&a.states, &preferred, &mut x);
    b.avoidance.apply(&b.states, &preferred, &mut y);
    assert_eq!(
        x.map(|c| (c.v.to_bits(), c.omega.to_bits())),
        y.map(|c| (c.v.to_bits(), c.omega.to_bits()))
    );
    assert_ne!(x, preferred);
}

#[test]
fn two_robots_standing_on_one_point_part_deterministically() {
    let starts = [Pose::new(1.0, 1.0, 0.0), Pose::new(1.0, 1.0, 0.0)];
    let goals = [Pose::new(5.0, 1.0, 0.0), Pose::new(-5.0, 1.0, 0.0)];
    let mut run = Run::new(&starts, &goals, &open(30.0));
    let preferred = [Command::new(0.0, 0.3), Command::new(0.0, 0.3)];
    let mut out = [Command::ZERO; 2];
    run.avoidance.apply(&run.states, &preferred, &mut out);
    assert!(out.iter().all(|c| c.is_finite()), "{out:?}");
    let a = unicycle::step(starts[0], out[0], DT);
    let b = unicycle::step(starts[1], out[1], DT);
    assert!((a.x - b.x).hypot(a.y - b.y) > 0.0, "they part: {out:?}");
    let mut again = [Command::ZERO; 2];
    run.avoidance.apply(&run.states, &preferred, &mut again);
    assert_eq!(out, again);
}

#[test]
fn a_neighbour_with_a_nan_state_does_not_poison_the_others() {
    let starts = [
        Pose::new(-3.0, 0.0, 0.0),
        Pose::new(-2.5, 0.2, 0.0),
        Pose::new(-2.0, -0.3, 0.0),
    ];
    let mut run = Run::new(&starts, &starts, &open(30.0));
    let preferred = [
        Command::new(0.4, 0.1),
        Command::new(0.3, 0.0),
        Command::new(0.2, -0.1),
    ];
    // Robot 1's position is NaN: it is nobody's neighbour, so robot 0 gets what it gets
    // without robot 1.
    let mut alone = Run::new(
        &[starts[0], starts[2]],
        &[starts[0], starts[2]],
        &open(30.0),
    );
    let mut expected = [Command::ZERO; 2];
    alone
        .avoidance
        .apply(&alone.states, &[preferred[0], preferred[2]], &mut expected);
    run.states[1].x = f64::NAN;
    let mut out = [Command::ZERO; 3];
    run.avoidance.apply(&run.states, &preferred, &mut out);
    assert_eq!((out[0], out[2]), (expected[0], expected[1]));
    assert_eq!(out[1], preferred[1], "its own command is the law's");
    // Robot 1's heading and speed are NaN: it counts as standing still where it is.
    run.states[1].x = starts[1].x;
    run.states[1].theta = f64::NAN;
    run.states[1].v = f64::NAN;
    run.avoidance.apply(&run.states, &preferred, &mut out);
    let mut still = Run::new(&starts, &starts, &open(30.0));
    still.states[1].v = 0.0;
    let mut expected = [Command::ZERO; 3];
    still
        .avoidance
        .apply(&still.states, &preferred, &mut expected);
    assert!(out.iter().all(|c| c.is_finite()), "{out:?}");
    assert_eq!((out[0], out[2]), (expected[0], expected[2]));
}

#[test]
fn a_long_horizon_does_not_reach_past_max_reach() {
    // Head-on at 1 m/s closing, 12 m apart: within a 60 s horizon, beyond MAX_REACH (10 m).
    let starts = [
        Pose::new(-6.0, 0.0, 0.0),
        Pose::new(6.0, 0.0, std::f64::consts::PI),
    ];
    let mut run = Run::new(&starts, &starts, &open(40.0));
    run.avoidance.settings.time_horizon = 60.0;
    for s in &mut run.states {
        s.v = 0.5;
    }
    let preferred = [Command::new(0.5, 0.0), Command::new(0.5, 0.0)];
    let mut out = [Command::ZERO; 2];
    run.avoidance.apply(&run.states, &preferred, &mut out);
    assert_eq!(out, preferred);
    // 8 m apart they are in reach and turn.
    run.states[1].x = 2.0;
    run.avoidance.apply(&run.states, &preferred, &mut out);
    assert_ne!(out, preferred);
}

#[test]
fn a_lone_robot_gets_the_laws_command() {
    let starts = [Pose::new(0.0, 0.0, 0.7)];
    let mut run = Run::new(&starts, &starts, &open(10.0));
    let preferred = [Command::new(0.37, -0.21)];
    let mut out = [Command::ZERO];
    run.avoidance.apply(&run.states, &preferred, &mut out);
    assert_eq!(out, preferred);
}

#[test]
fn one_neighbour_is_the_nearest_and_a_tie_goes_to_the_lower_id() {
    // Robots 1 and 2 as near robot 0, on either side of its way.
    let starts = [
        Pose::new(0.0, 0.0, 0.0),
        Pose::new(0.8, 0.3, std::f64::consts::PI),
        Pose::new(0.8, -0.3, std::f64::consts::PI),
    ];
    let preferred = [Command::new(0.5, 0.0); 3];
    let commands_of_0 = |robots: &[usize], neighbours: u32| {
        let poses: Vec<Pose> = robots.iter().map(|&i| starts[i]).collect();
        let mut run = Run::new(&poses, &poses, &open(20.0));
        run.avoidance.settings.neighbours = neighbours;
        for s in &mut run.states {
            s.v = 0.4;
        }
        let mut out = vec![Command::ZERO; robots.len()];
        run.avoidance
            .apply(&run.states, &preferred[..robots.len()], &mut out);
        out[0]
    };
    let with_1 = commands_of_0(&[0, 1], 1);
    assert_eq!(commands_of_0(&[0, 1, 2], 1), with_1);
    assert_ne!(commands_of_0(&[0, 2], 1), with_1, "the two differ");
}

/// Across controller groups: robot 0's group runs avoidance; robot 1 comes at it head-on.
/// Against a robot of a group that also runs it (cooperative) robot 0 takes half of the
/// avoidance; against one of a group that does not (it will not yield) all of it, so its
/// command moves farther from its preferred one. `apply_to` of one group's robots is
/// `apply`'s for them, every robot a neighbour.
#[test]
fn a_robot_yields_in_full_to_a_neighbour_of_a_group_without_avoidance() {
    let starts = [
        Pose::new(0.0, 0.0, 0.0),
        Pose::new(1.6, 0.05, std::f64::consts::PI),
    ];
    let mut run = Run::new(&starts, &starts, &open(30.0));
    for s in &mut run.states {
        s.v = 0.4;
    }
    let preferred = [Command::new(0.4, 0.0), Command::new(0.4, 0.0)];
    let mut all = [Command::ZERO; 2];
    run.avoidance.apply(&run.states, &preferred, &mut all);
    let mut reciprocal = [Command::ZERO];
    run.avoidance
        .apply_to(&run.states, &[0], &preferred[..1], &mut reciprocal);
    assert_eq!(
        reciprocal[0], all[0],
        "a group's robots get what apply gives them"
    );
    assert_ne!(reciprocal[0], preferred[0], "the encounter needs avoiding");
    let mut against_non_cooperative = run.avoidance.clone().with_cooperative(vec![true, false]);
    let mut full = [Command::ZERO];
    against_non_cooperative.apply_to(&run.states, &[0], &preferred[..1], &mut full);
    let wanted = super::drive::velocity_of(0.0, preferred[0]);
    let change = |c: Command| (super::drive::velocity_of(0.0, c) - wanted).norm();
    assert!(
        change(full[0]) > change(reciprocal[0]) + 1e-6,
        "full responsibility {:?} must yield more than half {:?}",
        full[0],
        reciprocal[0]
    );
    // The non-cooperative flag is about the neighbour: robot 1's own group not avoiding does
    // not change what robot 1 would be given, were it driven with avoidance.
    let mut one = [Command::ZERO];
    against_non_cooperative.apply_to(&run.states, &[1], &preferred[1..], &mut one);
    assert_eq!(one[0], all[1]);
}
