//! The wheel model through the real rapier world: what a robot does when commanded.

use fleet_protocol::scenario::{self, Overrides, ResolvedScenario};
use fleet_protocol::wire::RobotState;

use super::FleetWorld;

fn one_robot(friction: f64, extra: &str) -> ResolvedScenario {
    let text = format!(
        "[scenario]\nduration = 10.0\n[world]\nsize = [40.0, 40.0]\nfriction = {friction}\n{extra}\n\
         [[robots]]\nstart = [-15.0, 0.0, 0.0]\npark = [0.0, 0.0, 0.0]\n"
    );
    scenario::parse(&text, "test", "test", &Overrides::default()).unwrap()
}

fn state(w: &mut FleetWorld) -> RobotState {
    let mut s = [RobotState::default()];
    w.read_states(&mut s, &[false]);
    s[0]
}

/// Steps for `seconds`, returning the state after each step.
fn drive(w: &mut FleetWorld, v: f64, omega: f64, seconds: f64) -> Vec<RobotState> {
    w.set_command(0, v, omega);
    (0..(seconds * 200.0) as usize)
        .map(|_| {
            w.step();
            state(w)
        })
        .collect()
}

#[test]
fn straight_line_at_the_commanded_speed_without_drift() {
    let mut w = FleetWorld::new(&one_robot(0.8, ""));
    let trace = drive(&mut w, 0.5, 0.0, 6.0);
    let end = trace.last().unwrap();
    assert!(
        (end.v - 0.5).abs() < 0.005,
        "speed {} not within 1% of 0.5",
        end.v
    );
    assert!(
        end.y.abs() < 1e-3 && end.theta.abs() < 1e-3,
        "drifted: {end:?}"
    );
    // Wheel speeds match the kinematics: (V ∓ ω b/2)/r = 10 rad/s.
    assert!((end.wheel_left - 10.0).abs() < 0.1 && (end.wheel_right - 10.0).abs() < 0.1);
    // Distance: 6 s at 0.5 m/s less the short spin-up.
    let travelled = end.x + 15.0;
    assert!((2.9..3.0).contains(&travelled), "travelled {travelled}");
}

#[test]
fn spins_in_place_at_the_commanded_rate() {
    let mut w = FleetWorld::new(&one_robot(0.8, ""));
    let trace = drive(&mut w, 0.0, 1.0, 3.0);
    let end = trace.last().unwrap();
    assert!((end.omega - 1.0).abs() < 0.01, "ω = {}", end.omega);
    assert!(
        (end.x + 15.0).abs() < 1e-3 && end.y.abs() < 1e-3,
        "moved: {end:?}"
    );
    assert!(end.v.abs() < 1e-3);
}

fn peak_acceleration(trace: &[RobotState]) -> f64 {
    trace
        .windows(2)
        .map(|w| (w[1].v - w[0].v) * 200.0)
        .fold(0.0, f64::max)
}

#[test]
fn acceleration_is_bounded_by_mu_g_on_low_friction() {
    let mu = 0.2;
    let mut w = FleetWorld::new(&one_robot(mu, ""));
    let trace = drive(&mut w, 0.5, 0.0, 2.0);
    let peak = peak_acceleration(&trace);
    let mu_g = mu * 9.81;
    assert!(peak <= mu_g * 1.02, "peak {peak} above μg = {mu_g}");
    assert!(
        peak >= mu_g * 0.9,
        "peak {peak}: friction-limited start should reach μg"
    );
    // The wheels spin faster than the ground moves while they slip.
    let early = &trace[10];
    assert!(
        early.wheel_left * 0.05 > early.v + 0.01,
        "no slip: {early:?}"
    );
    assert!((trace.last().unwrap().v - 0.5).abs() < 0.005);
}

#[test]
fn the_torque_limit_bounds_acceleration() {
    // High friction: the motors, not the ground, limit: a = 2 τ / (r m) = 6 m/s² here.
    let mut w = FleetWorld::new(&one_robot(2.0, ""));
    let trace = drive(&mut w, 0.5, 0.0, 1.0);
    let peak = peak_acceleration(&trace);
    let torque_limited = 2.0 * 1.5 / (0.05 * 10.0);
    assert!(
        peak <= torque_limited * 1.03,
        "peak {peak} above {torque_limited}"
    );
    // Halving the torque limit halves the acceleration.
    let mut weak = FleetWorld::new(&one_robot(2.0, "[robot]\nmax-wheel-torque = 0.75"));
    let weak_peak = peak_acceleration(&drive(&mut weak, 0.5, 0.0, 1.0));
    assert!(weak_peak <= torque_limited / 2.0 * 1.03, "{weak_peak}");
    assert!(weak_peak > torque_limited / 2.0 * 0.8, "{weak_peak}");
}

#[test]
fn a_robot_driving_into_a_wall_stops_and_reports_it() {
    let mut w = FleetWorld::new(&one_robot(0.8, ""));
    w.set_command(0, -0.5, 0.0); // backwards into the wall at x = -20
    for _ in 0..(12.0 * 200.0) as usize {
        w.step();
    }
    let s = state(&mut w);
    assert!(s.x > -20.0 && s.x < -19.7, "{s:?}");
    assert_ne!(
        s.status,
        fleet_protocol::wire::RobotStatus::Ok as u32,
        "{s:?}"
    );
}

#[test]
fn continuous_collision_is_off_only_where_nothing_can_tunnel() {
    // 0.5 m/s at 200 Hz: 2.5 mm a step against a robot 0.36 m wide.
    assert!(!super::continuous_collision_needed(&one_robot(0.8, "")));
    // 1 Hz physics: 0.5 m a step, more than a tenth of anything.
    let slow_physics = one_robot(0.8, "[timing]\nphysics-hz = 1\ncontrol-hz = 1\n");
    assert!(super::continuous_collision_needed(&slow_physics));
    // A thin obstacle counts too.
    let mut thin = one_robot(0.8, "");
    thin.world
        .obstacles
        .push(fleet_protocol::scenario::Obstacle::Box {
            center: [5.0, 5.0],
            size: [0.004, 2.0],
            angle: 0.0,
        });
    assert!(super::continuous_collision_needed(&thin));
    // A long robot turning fast: its corners outrun v-max (review of issue 12).
    let mut spinner = one_robot(0.8, "");
    let p = &mut spinner.robots[0].params;
    p.footprint = [2.0, 0.1];
    p.omega_max = 10.0;
    assert!(super::continuous_collision_needed(&spinner));
}

/// `[noise]`'s wheel-radius spread: the wheels spin at the speeds the nominal radius asks for,
/// so the robot drives at the commanded speed times its own radius over the nominal one; a
/// table of zeros is the robot without the table, bit for bit.
#[test]
fn a_spread_wheel_radius_changes_the_speed_and_zeros_change_nothing() {
    let plain = drive(&mut FleetWorld::new(&one_robot(0.8, "")), 0.5, 0.0, 4.0);
    let zeros = "[noise]\nwheel-radius-spread = 0.0\nmass-spread = 0.0\nwheel-speed-sd = 0.0\n";
    let zero = drive(&mut FleetWorld::new(&one_robot(0.8, zeros)), 0.5, 0.0, 4.0);
    let bits = |t: &[RobotState]| -> Vec<[u64; 5]> {
        t.iter()
            .map(|s| [s.x, s.y, s.theta, s.v, s.omega].map(f64::to_bits))
            .collect()
    };
    assert_eq!(bits(&plain), bits(&zero));
    let s = one_robot(0.8, "[noise]\nwheel-radius-spread = 0.3\n");
    let real = crate::noise::params::Physical::spread(
        s.noise.as_ref().unwrap(),
        s.seed,
        0,
        &s.robots[0].params,
        0.8,
    );
    let ratio = real.wheel_radius / s.robots[0].params.wheel_radius;
    assert!(
        (ratio - 1.0).abs() > 0.01,
        "the draw hardly spread it: {ratio}"
    );
    let spread = drive(&mut FleetWorld::new(&s), 0.5, 0.0, 4.0);
    let v = spread.last().unwrap().v;
    assert!(
        (v - 0.5 * ratio).abs() < 0.01,
        "v {v}, radius ratio {ratio}"
    );
}

/// Actuation noise moves a commanded robot off its straight line, and leaves one commanded to
/// stand alone.
#[test]
fn actuation_noise_moves_a_commanded_robot_and_not_a_standing_one() {
    let s = one_robot(0.8, "[noise]\nwheel-speed-sd = 2.0\n");
    let noisy = |v: f64| {
        let mut w = FleetWorld::new(&s);
        w.set_command(0, v, 0.0);
        for tick in 0..100 {
            let (seed, sd) = (s.seed, 2.0);
            w.set_wheel_noise(|i| crate::noise::actuation::wheel_offsets(sd, seed, i, tick));
            for _ in 0..4 {
                w.step();
            }
        }
        state(&mut w)
    };
    let standing = noisy(0.0);
    assert_eq!((standing.x, standing.y, standing.theta), (-15.0, 0.0, 0.0));
    let moving = noisy(0.5);
    assert!(
        moving.y.abs() > 1e-3 || moving.theta.abs() > 1e-3,
        "{moving:?}"
    );
}
