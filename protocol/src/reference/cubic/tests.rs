use std::f64::consts::PI;

use super::*;
use crate::angle::wrap;
use crate::reference::trajectory::derived;

/// The homework's case: from the origin facing −y to (5, 5) facing −y, 0.5 m/s at both ends,
/// in 15 s.
fn homework() -> (BoundaryState, BoundaryState, f64) {
    (
        BoundaryState::new(0.0, 0.0, -PI / 2.0, 0.5),
        BoundaryState::new(5.0, 5.0, -PI / 2.0, 0.5),
        15.0,
    )
}

#[test]
fn boundary_poses_and_speeds_are_met() {
    let cases = [
        homework(),
        (
            BoundaryState::new(1.0, -2.0, 0.3, 0.2),
            BoundaryState::new(-3.0, 4.0, 2.9, 1.1),
            7.5,
        ),
        (
            BoundaryState::new(0.0, 0.0, PI, 1.0),
            BoundaryState::new(0.0, 0.0, 0.0, 1.0),
            4.0,
        ),
    ];
    for (start, end, tf) in cases {
        let c = CubicTrajectory::solve(start, end, tf).unwrap();
        for (b, t) in [(start, 0.0), (end, tf)] {
            let f = c.flat_at(t);
            let (theta, v, _) = derived(&f);
            assert!(
                (f.x - b.pose.x).abs() < 1e-9 && (f.y - b.pose.y).abs() < 1e-9,
                "{f:?} vs {b:?}"
            );
            assert!(
                (f.vx - b.speed * b.pose.theta.cos()).abs() < 1e-9,
                "{f:?} vs {b:?}"
            );
            assert!(
                (f.vy - b.speed * b.pose.theta.sin()).abs() < 1e-9,
                "{f:?} vs {b:?}"
            );
            assert!((v - b.speed).abs() < 1e-9 && wrap(theta.unwrap() - b.pose.theta).abs() < 1e-9);
        }
        // The sampled reference starts and ends on them too.
        let r = c.reference(0.01).unwrap();
        assert!((r.duration() - tf).abs() < 1e-12);
        let (first, last) = (r.first(), r.last());
        assert!((first.x - start.pose.x).abs() < 1e-9 && (last.y - end.pose.y).abs() < 1e-9);
        assert!(
            wrap(first.theta - start.pose.theta).abs() < 1e-9 && (last.v - end.speed).abs() < 1e-9
        );
    }
}

#[test]
fn a_straight_line_at_constant_speed_is_the_unique_solution() {
    let c = CubicTrajectory::solve(
        BoundaryState::new(0.0, 0.0, 0.0, 1.0),
        BoundaryState::new(2.0, 0.0, 0.0, 1.0),
        2.0,
    )
    .unwrap();
    for (a, b) in
        c.cx.iter()
            .zip([0.0, 1.0, 0.0, 0.0])
            .chain(c.cy.iter().zip([0.0; 4]))
    {
        assert!((a - b).abs() < 1e-12, "{c:?}");
    }
}

#[test]
fn derivatives_match_finite_differences_of_the_flat_outputs() {
    let (start, end, tf) = homework();
    let c = CubicTrajectory::solve(start, end, tf).unwrap();
    let h = 1e-5;
    for k in 1..100 {
        let t = tf * k as f64 / 100.0;
        let (a, f, b) = (c.flat_at(t - h), c.flat_at(t), c.flat_at(t + h));
        assert!(
            ((b.x - a.x) / (2.0 * h) - f.vx).abs() < 1e-8
                && ((b.y - a.y) / (2.0 * h) - f.vy).abs() < 1e-8
        );
        assert!(
            ((b.vx - a.vx) / (2.0 * h) - f.ax).abs() < 1e-8
                && ((b.vy - a.vy) / (2.0 * h) - f.ay).abs() < 1e-8
        );
    }
}

#[test]
fn theta_v_omega_satisfy_the_unicycle_identities() {
    let (start, end, tf) = homework();
    let c = CubicTrajectory::solve(start, end, tf).unwrap();
    let r = c.reference(0.01).unwrap();
    let s = r.samples();
    let dt = r.dt();
    for k in 1..s.len() - 1 {
        let p = &s[k];
        // ẋ = V cos θ, ẏ = V sin θ.
        assert!(
            (p.vx - p.v * p.theta.cos()).abs() < 1e-12
                && (p.vy - p.v * p.theta.sin()).abs() < 1e-12
        );
        // V = |ṗ| against the central difference of the positions (error O(dt²)).
        let fd_v = (s[k + 1].position() - s[k - 1].position()).norm() / (2.0 * dt);
        assert!((fd_v - p.v).abs() < 1e-5, "k = {k}: {fd_v} vs {}", p.v);
        // ω = θ̇ against the central difference of the headings of the cubic itself (the grid's
        // dt = 0.01 s is too coarse where ω changes fastest: it differs by ~1e-4 there).
        let heading = |t: f64| derived(&c.flat_at(t)).0.unwrap();
        let h = 1e-6;
        let fd_omega = wrap(heading(p.t + h) - heading(p.t - h)) / (2.0 * h);
        assert!(
            (fd_omega - p.omega).abs() < 1e-6,
            "k = {k}: {fd_omega} vs {}",
            p.omega
        );
        let fd_grid = wrap(s[k + 1].theta - s[k - 1].theta) / (2.0 * dt);
        assert!(
            (fd_grid - p.omega).abs() < 2e-4,
            "k = {k}: {fd_grid} vs {}",
            p.omega
        );
    }
}

#[test]
fn invalid_boundary_conditions_are_refused() {
    let (start, end, tf) = homework();
    let stopped = BoundaryState {
        speed: 0.0,
        ..start
    };
    assert_eq!(
        CubicTrajectory::solve(stopped, end, tf),
        Err(CubicError::ZeroSpeed(End::Start))
    );
    assert_eq!(
        CubicTrajectory::solve(start, BoundaryState { speed: 0.0, ..end }, tf),
        Err(CubicError::ZeroSpeed(End::Final))
    );
    assert_eq!(
        CubicTrajectory::solve(start, BoundaryState { speed: -0.5, ..end }, tf),
        Err(CubicError::NegativeSpeed(End::Final))
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(
            CubicTrajectory::solve(start, end, bad),
            Err(CubicError::BadDuration)
        );
    }
    let nan = BoundaryState::new(f64::NAN, 0.0, 0.0, 1.0);
    assert_eq!(
        CubicTrajectory::solve(nan, end, tf),
        Err(CubicError::NonFinite(End::Start))
    );
    assert_eq!(
        CubicTrajectory::solve(start, end, 1e-200),
        Err(CubicError::Singular)
    );
    assert!(CubicTrajectory::solve(start, end, tf)
        .unwrap()
        .reference(0.0)
        .is_err());
}
