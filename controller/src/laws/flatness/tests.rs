use std::f64::consts::PI;

use super::*;
use crate::laws::unicycle::step;
use fleet_protocol::reference::cubic::{BoundaryState, CubicTrajectory};
use fleet_protocol::reference::time_scaling::{scale, TimeScaling};
use fleet_protocol::reference::trajectory::{FlatSample, Reference};

const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
};
const GAINS: FlatnessGains = FlatnessGains {
    kp: [2.0, 2.0],
    kd: [2.8, 2.8],
    v_floor: 0.025,
};
const DT: f64 = 0.02;

/// Counter-clockwise circle of radius 1.5 about the origin at 0.3 m/s, from (1.5, 0).
fn circle() -> Reference {
    Reference::from_fn(40.0, 0.01, |t| FlatSample::on_circle(1.5, 0.2, t)).unwrap()
}

/// The homework's cubic, time-scaled to 0.9 of LIMITS.
fn scaled_cubic() -> Reference {
    let start = BoundaryState::new(0.0, 0.0, -PI / 2.0, 0.5);
    let end = BoundaryState::new(5.0, 5.0, -PI / 2.0, 0.5);
    let cubic = CubicTrajectory::solve(start, end, 15.0)
        .unwrap()
        .reference(0.01)
        .unwrap();
    scale(&cubic, &LIMITS, &TimeScaling::new(0.9)).unwrap()
}

/// The start of `reference` moved `lateral` m to its left and turned by `dtheta`.
fn offset_start(reference: &Reference, lateral: f64, dtheta: f64) -> Pose {
    let p = reference.first();
    Pose::new(
        p.x - lateral * p.theta.sin(),
        p.y + lateral * p.theta.cos(),
        p.theta + dtheta,
    )
}

/// Runs the closed loop on the ideal unicycle (exact integration of each held command) for
/// `seconds`; returns the position errors and the commands.
fn run(reference: &Reference, start: Pose, v0: f64, seconds: f64) -> (Vec<f64>, Vec<Command>) {
    let mut tracker = FlatnessTracker::new(GAINS, v0);
    let mut pose = start;
    let (mut errors, mut commands) = (Vec::new(), Vec::new());
    for k in 0..(seconds / DT).round() as usize {
        let r = reference.sample(k as f64 * DT);
        errors.push(((r.x - pose.x).powi(2) + (r.y - pose.y).powi(2)).sqrt());
        let cmd = tracker.update(pose, &r, DT, &LIMITS);
        assert!(cmd.is_finite(), "step {k}: {cmd:?}");
        assert!(
            cmd.v.abs() <= LIMITS.v_max && cmd.omega.abs() <= LIMITS.omega_max,
            "step {k}: {cmd:?}"
        );
        assert!(tracker.state().v.abs() <= LIMITS.v_max);
        commands.push(cmd);
        pose = step(pose, cmd, DT);
    }
    (errors, commands)
}

#[test]
fn tracking_error_from_an_offset_start_decays_below_a_centimetre() {
    // The circle runs at 0.3 m/s, well inside the limits. The scaled cubic runs at 0.9 of them
    // and starts into a turn at ω = 0.9 rad/s: with the offset ω saturates, the robot falls
    // ~0.39 m behind by t = 4 s, and it catches up with only v_max − 0.45 = 0.05 m/s of headroom,
    // so it settles later (below 1 cm from t ≈ 12.5 s).
    for (name, reference, settle) in [
        ("circle", circle(), 10.0),
        ("scaled cubic", scaled_cubic(), 14.0),
    ] {
        let start = offset_start(&reference, 0.3, 0.2);
        let (errors, _) = run(&reference, start, reference.first().v, reference.duration());
        assert!(errors[0] > 0.29);
        let settled = &errors[(settle / DT) as usize..];
        let worst = settled.iter().fold(0.0f64, |a, &b| a.max(b));
        assert!(
            worst < 0.01,
            "{name}: error after {settle} s up to {worst} m"
        );
        assert!(
            errors[errors.len() - 1] < 0.005,
            "{name}: final error {}",
            errors[errors.len() - 1]
        );
    }
}

#[test]
fn on_the_reference_the_command_is_the_feedforward() {
    let reference = circle();
    let p = reference.first();
    let mut tracker = FlatnessTracker::new(GAINS, p.v);
    let cmd = tracker.update(p.pose(), p, DT, &LIMITS);
    assert!(
        (cmd.v - 0.3).abs() < 1e-12 && (cmd.omega - 0.2).abs() < 1e-12,
        "{cmd:?}"
    );
    let (errors, _) = run(&reference, p.pose(), p.v, 20.0);
    assert!(
        errors.iter().all(|&e| e < 1e-3),
        "{:?}",
        errors.iter().fold(0.0f64, |a, &b| a.max(b))
    );
}

#[test]
fn starting_from_rest_gives_finite_commands_without_a_jump() {
    // A circular arc of radius 1.5 left from rest at constant angular acceleration:
    // φ = ½ α t², speed 1.5 α t, reaching 0.3 m/s at t = 10 s.
    let (r, alpha) = (1.5, 0.02);
    let reference = Reference::from_fn(10.0, 0.01, |t| {
        let (phi, rate) = (0.5 * alpha * t * t, alpha * t);
        let (s, c) = phi.sin_cos();
        FlatSample {
            x: r * s,
            y: r * (1.0 - c),
            vx: r * rate * c,
            vy: r * rate * s,
            ax: r * (alpha * c - rate * rate * s),
            ay: r * (alpha * s + rate * rate * c),
        }
    })
    .unwrap();
    assert_eq!(reference.first().v, 0.0);
    let (errors, commands) = run(&reference, Pose::new(0.0, 0.0, 0.0), 0.0, 10.0);
    let mut previous = Command::ZERO;
    for (k, c) in commands.iter().enumerate() {
        // The reference's own change per step: ΔV = 0.03 m/s² · dt, Δω = 0.02 rad/s² · dt.
        assert!(
            (c.v - previous.v).abs() < 1e-3 && (c.omega - previous.omega).abs() < 2e-3,
            "step {k}: {previous:?} → {c:?}"
        );
        previous = *c;
    }
    assert!(
        errors.iter().all(|&e| e < 0.01),
        "{:?}",
        errors.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    // At rest with an offset: finite, within limits (run checks), and converging.
    let (errors, _) = run(&reference, Pose::new(-0.2, 0.2, 0.5), 0.0, 10.0);
    assert!(
        errors[errors.len() - 1] < 0.02,
        "{}",
        errors[errors.len() - 1]
    );
}

#[test]
fn a_frozen_state_continues_the_command_stream_exactly() {
    let reference = scaled_cubic();
    let mut a = FlatnessTracker::new(GAINS, reference.first().v);
    let mut pose = offset_start(&reference, 0.2, -0.1);
    let mut b = None;
    for k in 0..800 {
        let r = reference.sample(k as f64 * DT);
        if k == 400 {
            b = Some(FlatnessTracker::from_state(GAINS, a.state()));
        }
        let ca = a.update(pose, &r, DT, &LIMITS);
        if let Some(b) = b.as_mut() {
            assert_eq!(b.update(pose, &r, DT, &LIMITS), ca, "step {k}");
        }
        pose = step(pose, ca, DT);
    }
    assert_eq!(a.state(), b.unwrap().state());
}

#[test]
fn the_integrated_speed_does_not_wind_up() {
    // A reference running at 2 m/s, four times v_max, for 5 s, then held at rest at x = 10 m.
    // V stays within ±v_max (run checks it at every step), so once the robot gets near the
    // held end it brakes from v_max, not from a wound-up speed, and does not overshoot much.
    let reference = Reference::from_fn(5.0, 0.01, |t| FlatSample {
        x: 2.0 * t,
        vx: 2.0,
        ..Default::default()
    })
    .unwrap();
    let mut tracker = FlatnessTracker::new(GAINS, 0.0);
    let mut pose = Pose::default();
    let mut farthest = 0.0f64;
    for k in 0..(40.0 / DT) as usize {
        let cmd = tracker.update(pose, &reference.sample(k as f64 * DT), DT, &LIMITS);
        assert!(tracker.state().v.abs() <= LIMITS.v_max && cmd.v.abs() <= LIMITS.v_max);
        pose = step(pose, cmd, DT);
        farthest = farthest.max(pose.x);
    }
    assert!(farthest < 10.05, "overshot to {farthest}");
    assert!(
        (pose.x - 10.0).abs() < 0.02 && pose.y.abs() < 1e-9,
        "{pose:?}"
    );
}

#[test]
fn non_finite_input_gives_the_zero_command_and_keeps_the_state() {
    let reference = circle();
    let p = *reference.first();
    let mut tracker = FlatnessTracker::new(GAINS, 0.3);
    for pose in [
        Pose::new(f64::NAN, 0.0, 0.0),
        Pose::new(0.0, 0.0, f64::INFINITY),
    ] {
        assert_eq!(tracker.update(pose, &p, DT, &LIMITS), Command::ZERO);
        assert_eq!(tracker.state().v, 0.3);
    }
    let bad = RefPoint { ax: f64::NAN, ..p };
    assert_eq!(tracker.update(p.pose(), &bad, DT, &LIMITS), Command::ZERO);
    assert_eq!(
        tracker.update(p.pose(), &p, f64::NAN, &LIMITS),
        Command::ZERO
    );
    assert_eq!(tracker.state().v, 0.3);
    assert_eq!(FlatnessTracker::new(GAINS, f64::NAN).state().v, 0.0);
    // V exactly 0 and a reference at rest: no division by zero.
    let mut at_rest = FlatnessTracker::new(GAINS, 0.0);
    let still = p.at_rest(p.t);
    assert!(at_rest
        .update(Pose::new(1.0, 1.0, 2.0), &still, DT, &LIMITS)
        .is_finite());
}
