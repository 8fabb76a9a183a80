use std::f64::consts::PI;

use super::*;
use crate::reference::cubic::{BoundaryState, CubicTrajectory};
use crate::reference::trajectory::RefPoint;

const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
};
const OPTIONS: TimeScaling = TimeScaling::new(0.9);

/// The homework's cubic: peaks at V ≈ 0.8 m/s and |ω| ≈ 1.5 rad/s, infeasible for LIMITS.
fn homework() -> Reference {
    let start = BoundaryState::new(0.0, 0.0, -PI / 2.0, 0.5);
    let end = BoundaryState::new(5.0, 5.0, -PI / 2.0, 0.5);
    CubicTrajectory::solve(start, end, 15.0)
        .unwrap()
        .reference(0.01)
        .unwrap()
}

/// Straight along x with speed V(t) = 0.3 + 0.3 sin(π t / 4) on [0, 4]: above 0.45 in the
/// middle third only.
fn bump() -> Reference {
    let w = PI / 4.0;
    Reference::from_fn(4.0, 0.01, |t| FlatSample {
        x: 0.3 * t + 0.3 * (1.0 - (w * t).cos()) / w,
        vx: 0.3 + 0.3 * (w * t).sin(),
        ax: 0.3 * w * (w * t).cos(),
        ..Default::default()
    })
    .unwrap()
}

/// A circle of radius 2 at 0.3 m/s (ω = 0.15): feasible.
fn slow_circle() -> Reference {
    Reference::from_fn(20.0, 0.01, |t| {
        let (s, c) = (0.15 * t).sin_cos();
        FlatSample {
            x: 2.0 * c,
            y: 2.0 * s,
            vx: -0.3 * s,
            vy: 0.3 * c,
            ax: -0.045 * c,
            ay: -0.045 * s,
        }
    })
    .unwrap()
}

/// Largest |V| / (m v_max) and |ω| / (m ω_max) over the samples.
fn worst_ratios(r: &Reference, o: &TimeScaling) -> (f64, f64) {
    let f = |g: fn(&RefPoint) -> f64, lim: f64| {
        r.samples().iter().map(g).fold(0.0, f64::max) / (o.margin * lim)
    };
    (
        f(|p| p.v, LIMITS.v_max),
        f(|p| p.omega.abs(), LIMITS.omega_max),
    )
}

fn assert_same_geometry(original: &Reference, scaled: &Reference) {
    for p in scaled.samples() {
        let d = original.nearest(p.position()).distance;
        assert!(d < 1e-12, "{p:?} is {d} m off the original path");
    }
    assert!((scaled.first().position() - original.first().position()).norm() < 1e-12);
    assert!((scaled.last().position() - original.last().position()).norm() < 1e-12);
    // The new samples lie on the original segments but between their vertices: the new polyline
    // cuts the original's corners, by the sagitta of a grid step (~1e-6 relative here).
    let shortfall = original.length() - scaled.length();
    assert!(
        shortfall > -1e-9 && shortfall < 1e-5 * original.length(),
        "{} vs {}",
        scaled.length(),
        original.length()
    );
}

#[test]
fn an_infeasible_cubic_is_brought_within_the_limits() {
    let original = homework();
    let (v0, w0) = worst_ratios(&original, &OPTIONS);
    assert!(
        v0 > 1.5 && w0 > 1.5,
        "the example must be infeasible: {v0}, {w0}"
    );
    let scaled = scale(&original, &LIMITS, &OPTIONS).unwrap();
    let (v, w) = worst_ratios(&scaled, &OPTIONS);
    // V holds between the grid points exactly; ω up to the interpolation's O(dt²).
    assert!(v <= 1.0 + 1e-12, "V ratio {v}");
    assert!(w <= 1.0 + 1e-4, "ω ratio {w}");
    assert!(
        scaled.duration() > original.duration() + 1.0,
        "{} vs {}",
        scaled.duration(),
        original.duration()
    );
    assert!(scaled.dt() <= original.dt());
    assert_same_geometry(&original, &scaled);
}

#[test]
fn a_feasible_trajectory_keeps_its_timing() {
    for original in [slow_circle(), homework()] {
        // The homework cubic (V ≤ 0.91, |ω| ≤ 1.57) is feasible for limits four times as wide.
        let wide = Limits {
            v_max: 2.0,
            omega_max: 4.0,
        };
        let scaled = scale(&original, &wide, &OPTIONS).unwrap();
        assert!((scaled.duration() - original.duration()).abs() < 1e-9);
        assert_eq!(scaled.samples().len(), original.samples().len());
        for (a, b) in original.samples().iter().zip(scaled.samples()) {
            assert!(
                (a.position() - b.position()).norm() < 1e-9
                    && (a.velocity() - b.velocity()).norm() < 1e-9
            );
            assert!((a.ax - b.ax).abs() < 1e-9 && (a.ay - b.ay).abs() < 1e-9);
        }
    }
}

#[test]
fn only_the_infeasible_part_is_slowed() {
    let original = bump();
    let scaled = scale(&original, &LIMITS, &OPTIONS).unwrap();
    assert_same_geometry(&original, &scaled);
    // Every sample moves at min(V of the original at that place, 0.45), up to the change of
    // speed over one grid step (a·dt ≈ 2e-3) in the two steps where the bound starts and stops
    // binding: there λ = 1/g is interpolated across the kink of min().
    let mut worst = 0.0f64;
    for p in scaled.samples() {
        let n = original.nearest(p.position());
        let (a, b) = (
            original.samples()[n.segment],
            original.samples()[n.segment + 1],
        );
        let v = a.v + n.fraction * (b.v - a.v);
        let err = (p.v - v.min(0.45)).abs();
        assert!(err < 1e-3, "{p:?} vs {v}");
        if (v - 0.45).abs() > 0.01 {
            worst = worst.max(err);
        }
    }
    assert!(worst < 1e-9, "away from the kinks: {worst}");
    // Before the speed first reaches 0.45 (t = 2/3 s, in the grid step from 0.66 s) the timing
    // is the original's: the reference is where the original was at the same time.
    for b in scaled.samples().iter().take_while(|p| p.t <= 0.66) {
        let a = original.sample(b.t);
        assert!(
            (a.x - b.x).abs() < 1e-12 && (a.vx - b.vx).abs() < 1e-12 && (a.ax - b.ax).abs() < 1e-12,
            "{a:?} vs {b:?}"
        );
    }
    assert!(scaled.duration() > original.duration());
}

#[test]
fn derivatives_of_the_scaled_reference_are_consistent() {
    let scaled = scale(&homework(), &LIMITS, &OPTIONS).unwrap();
    let (s, dt) = (scaled.samples(), scaled.dt());
    let acc = |p: &RefPoint| nalgebra::Vector2::new(p.ax, p.ay);
    // Trapezoid residuals per step: the velocity integrates to the positions, the acceleration
    // to the velocities. The retimed acceleration jumps (by up to ~0.17 m/s² here) where a bound
    // starts or stops binding, because λ = min(…) has a kink there, so the velocity residual is
    // bounded by that jump × dt, not by O(dt³).
    for w in s.windows(2) {
        let dx =
            w[1].position() - w[0].position() - (w[0].velocity() + w[1].velocity()) * (0.5 * dt);
        let dv = w[1].velocity() - w[0].velocity() - (acc(&w[0]) + acc(&w[1])) * (0.5 * dt);
        assert!(
            dx.norm() < 1e-5 && dv.norm() < 2e-3,
            "{:?}: {} {}",
            w[0],
            dx.norm(),
            dv.norm()
        );
    }
    // Central differences of the velocity match the acceleration except at those few kinks
    // (and ~1e-3 where the ω bound binds: ġ is constant per original grid step, so λ̇ steps
    // at each original sample).
    let bad = (1..s.len() - 1)
        .filter(|&k| {
            ((s[k + 1].velocity() - s[k - 1].velocity()) / (2.0 * dt) - acc(&s[k])).norm() > 5e-3
        })
        .count();
    assert!(bad * 100 < s.len(), "{bad} of {} samples", s.len());
}

#[test]
fn a_trajectory_at_rest_at_both_ends_keeps_its_rest_and_timing() {
    // Straight, from rest to rest: x = 3t² − 2t³ (V ≤ 1.5 at t = ½).
    let original = Reference::from_fn(1.0, 0.01, |t| FlatSample {
        x: t * t * (3.0 - 2.0 * t),
        vx: 6.0 * t * (1.0 - t),
        ax: 6.0 - 12.0 * t,
        ..Default::default()
    })
    .unwrap();
    let wide = Limits {
        v_max: 2.0,
        omega_max: 1.0,
    };
    let same = scale(&original, &wide, &OPTIONS).unwrap();
    assert!((same.duration() - 1.0).abs() < 1e-9);
    let slowed = scale(&original, &LIMITS, &OPTIONS).unwrap();
    for r in [&same, &slowed] {
        assert!(r
            .samples()
            .iter()
            .all(|p| p.v.is_finite() && p.omega.is_finite() && p.ax.is_finite()));
        assert_eq!((r.first().v, r.last().v), (0.0, 0.0));
        assert_same_geometry(&original, r);
    }
    assert!(worst_ratios(&slowed, &OPTIONS).0 <= 1.0 + 1e-12);
    // At least the 1 m at 0.45 m/s, plus getting up to speed and back.
    assert!(slowed.duration() > 1.0 / 0.45, "{}", slowed.duration());
}

#[test]
fn leaving_a_rest_point_on_a_curve_is_finite_and_within_the_bounds() {
    // From rest, x = t², y = t³: the curvature ~ 1/t is unbounded at the start, but ω = θ̇
    // tends to 1.5 rad/s, infeasible, so the start is slowed.
    let original = Reference::from_fn(1.0, 0.01, |t| FlatSample {
        x: t * t,
        y: t * t * t,
        vx: 2.0 * t,
        vy: 3.0 * t * t,
        ax: 2.0,
        ay: 6.0 * t,
    })
    .unwrap();
    let scaled = scale(&original, &LIMITS, &OPTIONS).unwrap();
    assert!(
        scaled.duration().is_finite()
            && scaled
                .samples()
                .iter()
                .all(|p| p.omega.is_finite() && p.v.is_finite())
    );
    assert_same_geometry(&original, &scaled);
    let (v, w) = worst_ratios(&scaled, &OPTIONS);
    assert!(v <= 1.0 + 1e-12 && w <= 1.0 + 1e-4, "{v}, {w}");
    assert!(scaled.duration() > original.duration() && scaled.first().v == 0.0);
}

#[test]
fn the_floor_gives_way_only_on_millimetre_curves() {
    // Circles at ω = 15 rad/s; the floor binds below radius v_floor/(m ω_max) = 1.1 mm.
    for radius in [3.3e-5, 3.3e-4, 3.3e-3, 0.5] {
        let v = 15.0 * radius;
        let original = Reference::from_fn(1.0, 0.01, |t| {
            let (s, c) = (15.0 * t).sin_cos();
            FlatSample {
                x: radius * c,
                y: radius * s,
                vx: -v * s,
                vy: v * c,
                ax: -15.0 * v * c,
                ay: -15.0 * v * s,
            }
        })
        .unwrap();
        let scaled = scale(&original, &LIMITS, &OPTIONS).unwrap();
        assert!(
            scaled.duration().is_finite() && scaled.samples().iter().all(|p| p.omega.is_finite())
        );
        let worst_omega = worst_ratios(&scaled, &OPTIONS).1 * 0.9;
        let floor = v.min(OPTIONS.v_floor);
        if radius > OPTIONS.v_floor / 0.9 {
            assert!(
                worst_omega <= 0.9 * (1.0 + 1e-4),
                "r = {radius}: ω up to {worst_omega}"
            );
        } else {
            // Slowed to the floor (or not at all below it), ω = 15 · floor / V.
            let expected = 15.0 * floor / v;
            assert!(
                (worst_omega - expected).abs() < 1e-6 * expected,
                "r = {radius}: {worst_omega} vs {expected}"
            );
        }
        // Between the original samples the interpolated velocity is a chord of its rotation
        // (0.15 rad per step): shorter by up to 1 − cos(0.075) ≈ 3e-3.
        assert!(scaled
            .samples()
            .iter()
            .all(|p| p.v >= floor.min(0.45) * (1.0 - 3e-3)));
    }
}

#[test]
fn acceleration_limit_bounds_the_change_of_speed() {
    let options = TimeScaling {
        a_max: Some(0.2),
        ..OPTIONS
    };
    for (name, original) in [("bump", bump()), ("homework", homework())] {
        let scaled = scale(&original, &LIMITS, &options).unwrap();
        let s = scaled.samples();
        let worst = s
            .windows(2)
            .map(|w| (w[1].v - w[0].v).abs() / scaled.dt())
            .fold(0.0, f64::max);
        assert!(worst <= 0.9 * 0.2 * 1.02, "dV/dτ up to {worst}");
        let (v, w) = worst_ratios(&scaled, &options);
        assert!(v <= 1.0 + 1e-12 && w <= 1.0 + 1e-4, "{v}, {w}");
        assert_same_geometry(&original, &scaled);
        // The bump starts at 0.3 m/s: kept (the limit bounds the change, not the start). The
        // homework starts at 0.5 m/s on a curve that must be slowed soon after: the backward
        // pass lowers its start.
        if name == "bump" {
            assert!((s[0].v - 0.3).abs() < 1e-12, "{:?}", s[0]);
        }
    }
}

#[test]
fn invalid_options_are_refused() {
    let r = slow_circle();
    assert_eq!(
        scale(&r, &LIMITS, &TimeScaling::new(0.0)),
        Err(ScalingError::BadMargin)
    );
    assert_eq!(
        scale(&r, &LIMITS, &TimeScaling::new(1.1)),
        Err(ScalingError::BadMargin)
    );
    assert_eq!(
        scale(
            &r,
            &Limits {
                v_max: 0.0,
                omega_max: 1.0
            },
            &OPTIONS
        ),
        Err(ScalingError::BadLimits)
    );
    assert_eq!(
        scale(
            &r,
            &LIMITS,
            &TimeScaling {
                a_max: Some(-1.0),
                ..OPTIONS
            }
        ),
        Err(ScalingError::BadAcceleration)
    );
    assert_eq!(
        scale(
            &r,
            &LIMITS,
            &TimeScaling {
                v_floor: 0.0,
                ..OPTIONS
            }
        ),
        Err(ScalingError::BadFloor)
    );
    assert_eq!(
        scale(
            &r,
            &LIMITS,
            &TimeScaling {
                v_floor: 0.5,
                ..OPTIONS
            }
        ),
        Err(ScalingError::BadFloor)
    );
    let unlimited = Limits {
        v_max: f64::INFINITY,
        omega_max: f64::INFINITY,
    };
    assert!((scale(&r, &unlimited, &OPTIONS).unwrap().duration() - r.duration()).abs() < 1e-9);
}
