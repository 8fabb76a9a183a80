use std::f64::consts::PI;

use super::*;
use crate::laws::unicycle::step;

const GAINS: ParkingSettings = ParkingSettings {
    k1: 0.5,
    k2: 1.2,
    k3: 0.8,
    position_tolerance: 0.05,
    heading_tolerance: 0.1,
};
const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
};
const NO_LIMITS: Limits = Limits {
    v_max: f64::INFINITY,
    omega_max: f64::INFINITY,
};

/// Simulates the ideal unicycle under the parking law; returns the final pose, whether it
/// parked, and the Lyapunov values along the way.
fn simulate(start: Pose, goal: Pose, limits: &Limits, seconds: f64) -> (Pose, bool, Vec<f64>) {
    let dt = 0.002;
    let mut pose = start;
    let mut trace = Vec::new();
    for _ in 0..(seconds / dt) as usize {
        let (cmd, mode) = parking_command(pose, goal, &GAINS, limits);
        assert!(cmd.is_finite(), "NaN at {pose:?}");
        if mode == ParkingMode::Parked {
            return (pose, true, trace);
        }
        if mode == ParkingMode::Approach {
            trace.push(lyapunov(&polar(pose, goal), GAINS.k3));
        }
        pose = step(pose, cmd, dt);
    }
    (pose, false, trace)
}

fn spread_of_starts() -> Vec<Pose> {
    let mut starts = Vec::new();
    for &(x, y) in &[
        (3.0, 0.0),
        (-3.0, 0.0),
        (0.0, 3.0),
        (0.0, -2.0),
        (2.0, 2.0),
        (-1.5, -2.5),
        (0.3, 0.0),
    ] {
        for k in 0..8 {
            starts.push(Pose::new(x, y, -PI + k as f64 * PI / 4.0));
        }
    }
    starts
}

#[test]
fn parks_from_a_spread_of_starts_with_saturation() {
    let goal = Pose::new(0.5, -0.5, 0.7);
    for s in spread_of_starts() {
        let start = Pose::new(s.x + goal.x, s.y + goal.y, s.theta);
        let (end, parked, _) = simulate(start, goal, &LIMITS, 120.0);
        assert!(parked, "did not park from {start:?}, ended at {end:?}");
    }
}

#[test]
fn lyapunov_never_increases_on_unsaturated_runs() {
    let goal = Pose::new(0.0, 0.0, 0.0);
    for start in spread_of_starts() {
        let (_, parked, trace) = simulate(start, goal, &NO_LIMITS, 120.0);
        assert!(parked, "did not park from {start:?}");
        for w in trace.windows(2) {
            // The discrete step's own error is O(dt²); α and δ wrap only far from 0, never on a
            // decreasing run.
            assert!(
                w[1] <= w[0] + 1e-6,
                "L rose from {} to {} starting at {start:?}",
                w[0],
                w[1]
            );
        }
    }
}

#[test]
fn singular_places_give_no_nan() {
    let goal = Pose::new(1.0, 2.0, 0.3);
    let cases = [
        goal,                              // ρ = 0, on the goal pose
        Pose::new(1.0, 2.0, 0.3 + PI),     // ρ = 0, facing the wrong way
        Pose::new(2.0, 2.0, PI),           // α = 0 (pointing at the goal along the x axis)
        Pose::new(0.0, 2.0, PI),           // α = ±π (goal straight behind)
        Pose::new(1.0 + 1e-300, 2.0, 0.0), // ρ denormal
    ];
    for pose in cases {
        let (cmd, _) = parking_command(pose, goal, &GAINS, &LIMITS);
        assert!(cmd.is_finite(), "{pose:?} gave {cmd:?}");
        let p = polar(pose, goal);
        assert!(p.alpha.is_finite() && p.delta.is_finite());
    }
}

#[test]
fn alpha_zero_uses_the_limit_of_sin_over_alpha() {
    // Robot on the goal's x axis behind it, facing it: α = 0, δ = 0 → ω = 0, V = k1 ρ.
    let goal = Pose::new(0.0, 0.0, 0.0);
    let p = polar(Pose::new(-1.0, 0.0, 0.0), goal);
    assert!(p.alpha.abs() < 1e-12 && p.delta.abs() < 1e-12, "{p:?}");
    let cmd = polar_law(&p, &GAINS);
    assert!(
        (cmd.v - 0.5).abs() < 1e-12 && cmd.omega.abs() < 1e-12,
        "{cmd:?}"
    );
}

#[test]
fn on_the_goal_facing_the_wrong_way_turns_in_place_and_parks() {
    let goal = Pose::new(0.0, 0.0, 0.0);
    for theta in [PI, -PI + 1e-9, 2.6, -2.6, 1.0] {
        let start = Pose::new(0.0, 0.0, theta);
        let (cmd, mode) = parking_command(start, goal, &GAINS, &LIMITS);
        assert_eq!(mode, ParkingMode::TurnInPlace);
        assert_eq!(cmd.v, 0.0);
        let (end, parked, _) = simulate(start, goal, &LIMITS, 30.0);
        assert!(parked, "from θ = {theta}: ended at {end:?}");
    }
}

#[test]
fn on_the_goal_pose_reports_parked_with_zero_command() {
    let goal = Pose::new(3.0, -1.0, 1.0);
    let (cmd, mode) = parking_command(goal, goal, &GAINS, &LIMITS);
    assert_eq!((cmd, mode), (Command::ZERO, ParkingMode::Parked));
}

#[test]
fn commands_respect_the_limits() {
    let goal = Pose::new(0.0, 0.0, 0.0);
    for s in spread_of_starts() {
        let far = Pose::new(s.x * 10.0, s.y * 10.0, s.theta);
        let (cmd, _) = parking_command(far, goal, &GAINS, &LIMITS);
        assert!(cmd.v.abs() <= LIMITS.v_max + 1e-12 && cmd.omega.abs() <= LIMITS.omega_max + 1e-12);
    }
}

#[test]
fn polar_coordinates_match_the_definition() {
    // Goal at the origin facing +x; robot at (0, 1) facing +x: x' = 0, y' = 1, θ' = 0,
    // α = atan2(1, 0) + π = 3π/2 → wrapped −π/2, δ = −π/2.
    let p = polar(Pose::new(0.0, 1.0, 0.0), Pose::new(0.0, 0.0, 0.0));
    assert!((p.rho - 1.0).abs() < 1e-12);
    assert!((p.alpha + PI / 2.0).abs() < 1e-12, "{p:?}");
    assert!((p.delta + PI / 2.0).abs() < 1e-12);
    // A rotated goal frame: goal facing +y at (1, 1); robot at (1, 0) is 1 m behind it.
    let q = polar(Pose::new(1.0, 0.0, PI / 2.0), Pose::new(1.0, 1.0, PI / 2.0));
    assert!(
        (q.rho - 1.0).abs() < 1e-12 && q.alpha.abs() < 1e-12 && q.heading_error.abs() < 1e-12,
        "{q:?}"
    );
}
