use std::f64::consts::PI;

use super::*;

/// Counter-clockwise circle of radius r about the origin at angular rate w, from (r, 0).
fn circle(r: f64, w: f64) -> impl Fn(f64) -> FlatSample {
    move |t| FlatSample::on_circle(r, w, t)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn derived_quantities_of_a_circle() {
    let (r, w) = (2.0, 0.25);
    let reference = Reference::from_fn(10.0, 0.01, circle(r, w)).unwrap();
    for p in reference.samples() {
        assert!(close(p.v, r * w, 1e-12), "{p:?}");
        assert!(close(p.omega, w, 1e-12), "{p:?}");
        assert!(
            close(wrap(p.theta - (w * p.t + PI / 2.0)), 0.0, 1e-12),
            "{p:?}"
        );
    }
}

#[test]
fn clockwise_motion_has_negative_omega_and_positive_speed() {
    let reference = Reference::from_fn(5.0, 0.01, circle(1.0, -0.5)).unwrap();
    for p in reference.samples() {
        assert!(
            close(p.v, 0.5, 1e-12) && close(p.omega, -0.5, 1e-12),
            "{p:?}"
        );
    }
}

#[test]
fn grid_ends_exactly_at_the_duration() {
    let reference = Reference::from_fn(1.234, 0.01, circle(1.0, 1.0)).unwrap();
    assert!(reference.dt() <= 0.01);
    assert_eq!(reference.samples().len(), 125);
    assert!(close(reference.duration(), 1.234, 1e-12));
    assert!(close(reference.last().x, 1.234f64.cos(), 1e-15));
    for (k, p) in reference.samples().iter().enumerate() {
        assert!(close(p.t, k as f64 * reference.dt(), 1e-12));
    }
}

#[test]
fn rest_samples_have_no_nan_and_carry_the_heading() {
    // Starts at rest along +y (accelerating), stops at the end: x = 0, y = t²(3 − 2t) on [0, 1].
    let reference = Reference::from_fn(1.0, 0.01, |t| FlatSample {
        y: t * t * (3.0 - 2.0 * t),
        vy: 6.0 * t * (1.0 - t),
        ay: 6.0 - 12.0 * t,
        ..Default::default()
    })
    .unwrap();
    for p in reference.samples() {
        assert!(
            p.theta.is_finite() && p.v.is_finite() && p.omega.is_finite(),
            "{p:?}"
        );
        assert!(close(p.theta, PI / 2.0, 1e-12), "{p:?}");
        assert!(close(p.omega, 0.0, 1e-12));
    }
    assert_eq!(reference.first().v, 0.0);
    assert!(reference.last().v < 1e-12);
    // All at rest: heading 0, everything finite.
    let still = Reference::from_samples(
        0.1,
        &[FlatSample {
            x: 1.0,
            ..Default::default()
        }; 3],
    )
    .unwrap();
    assert!(still
        .samples()
        .iter()
        .all(|p| p.theta == 0.0 && p.v == 0.0 && p.omega == 0.0));
    let s = still.sample(0.15);
    assert!(s.theta == 0.0 && s.v == 0.0 && s.x == 1.0);
}

#[test]
fn sample_interpolates_linearly_between_grid_points() {
    let reference = Reference::from_fn(2.0, 0.1, circle(1.0, 1.0)).unwrap();
    let (a, b) = (reference.samples()[3], reference.samples()[4]);
    let m = reference.sample(0.5 * (a.t + b.t));
    assert!(close(m.x, 0.5 * (a.x + b.x), 1e-12) && close(m.vy, 0.5 * (a.vy + b.vy), 1e-12));
    assert!(close(m.ax, 0.5 * (a.ax + b.ax), 1e-12));
    // θ, V, ω are derived from the interpolated values, and near the exact ones.
    let exact = circle(1.0, 1.0)(m.t);
    assert!(close(m.x, exact.x, 0.1 * 0.1 / 8.0 + 1e-12));
    assert!(
        close(m.theta, wrap(m.t + PI / 2.0), 1e-2) && close(m.omega, 1.0, 1e-2),
        "{m:?}"
    );
    // On a grid point: that sample.
    let g = reference.sample(a.t);
    assert!(close(g.x, a.x, 1e-12) && close(g.theta, a.theta, 1e-12));
}

#[test]
fn sample_before_the_start_and_after_the_end() {
    let reference = Reference::from_fn(2.0, 0.1, circle(1.0, 1.0)).unwrap();
    assert_eq!(reference.sample(-1.0), *reference.first());
    assert_eq!(reference.sample(f64::NAN), *reference.first());
    let end = reference.sample(5.0);
    let last = reference.last();
    assert_eq!(
        (end.t, end.x, end.y, end.theta),
        (5.0, last.x, last.y, last.theta)
    );
    assert_eq!(
        (end.vx, end.vy, end.ax, end.ay, end.v, end.omega),
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    );
    assert_eq!(reference.sample(reference.duration()).v, 0.0);
}

#[test]
fn length_and_nearest_of_a_polyline() {
    // Straight line along x at 1 m/s for 3 s.
    let reference = Reference::from_fn(3.0, 0.5, |t| FlatSample {
        x: t,
        vx: 1.0,
        ..Default::default()
    })
    .unwrap();
    assert!(close(reference.length(), 3.0, 1e-12));
    let n = reference.nearest(Point2::new(1.2, -0.4));
    assert!(
        close(n.distance, 0.4, 1e-12) && close(n.arc_length, 1.2, 1e-12),
        "{n:?}"
    );
    assert_eq!(n.segment, 2);
    let beyond = reference.nearest(Point2::new(5.0, 0.0));
    assert!(close(beyond.distance, 2.0, 1e-12) && close(beyond.arc_length, 3.0, 1e-12));
}

#[test]
fn path_nearest_between_respects_the_window() {
    // An L: (0,0) → (2,0) → (2,2), then back to (0,2).
    let pts = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)].map(|(x, y)| Point2::new(x, y));
    let path = Path::try_new(pts.to_vec()).unwrap();
    assert!(close(path.length(), 6.0, 1e-12));
    let p = Point2::new(0.5, 1.0); // 1 m from the first and the last segment
    let whole = path.nearest(p);
    assert!(
        close(whole.distance, 1.0, 1e-12) && close(whole.arc_length, 0.5, 1e-12),
        "tie → smaller s"
    );
    let later = path.nearest_between(p, 1.0, 6.0);
    assert!(
        close(later.distance, 1.0, 1e-12) && close(later.arc_length, 5.5, 1e-12),
        "{later:?}"
    );
    let window = path.nearest_between(p, 2.5, 3.5);
    assert!(
        close(window.arc_length, 3.0, 1e-12) && close(window.distance, 1.5, 1e-12),
        "{window:?}"
    );
    let clipped = path.nearest_between(p, 1.0, 3.0);
    assert!(
        close(clipped.arc_length, 1.0, 1e-12),
        "window start (1, 0) is nearest: {clipped:?}"
    );
    assert!(close(path.point_at(5.5).x, 0.5, 1e-12) && path.point_at(99.0) == pts[3]);
    assert_eq!(path.point_at(-1.0), pts[0]);
    // One point, and repeated points.
    let one = Path::try_new(vec![Point2::new(1.0, 1.0)]).unwrap();
    assert!(
        close(one.nearest(Point2::origin()).distance, 2f64.sqrt(), 1e-12) && one.length() == 0.0
    );
    let rep = Path::try_new(vec![pts[0], pts[0], pts[1]]).unwrap();
    assert!(close(
        rep.nearest(Point2::new(1.0, 1.0)).arc_length,
        1.0,
        1e-12
    ));
}

#[test]
fn invalid_input_is_refused() {
    let f = FlatSample::default();
    assert_eq!(
        Reference::from_samples(0.0, &[f]),
        Err(SamplingError::BadTimeStep)
    );
    assert_eq!(
        Reference::from_samples(f64::NAN, &[f]),
        Err(SamplingError::BadTimeStep)
    );
    assert_eq!(Reference::from_samples(0.1, &[]), Err(SamplingError::Empty));
    let bad = FlatSample {
        ax: f64::INFINITY,
        ..f
    };
    assert_eq!(
        Reference::from_samples(0.1, &[f, bad]),
        Err(SamplingError::NonFinite { index: 1 })
    );
    assert_eq!(
        Reference::from_fn(-1.0, 0.1, |_| f),
        Err(SamplingError::BadDuration)
    );
    assert_eq!(
        Reference::from_fn(1.0, 0.0, |_| f),
        Err(SamplingError::BadTimeStep)
    );
    assert_eq!(Path::try_new(vec![]), Err(SamplingError::Empty));
    // A single sample is a valid (zero-length) reference.
    let one = Reference::from_samples(0.1, &[f]).unwrap();
    assert_eq!(one.duration(), 0.0);
    assert_eq!(one.sample(1.0).t, 1.0);
}

/// The search from a hint gives what the binary search gives, for a growing arc length over
/// repeated points and past both ends, and for a hint ahead of it (which it must not trust).
#[test]
fn the_hinted_search_finds_what_the_binary_search_finds() {
    let pts = [
        (0.0, 0.0),
        (1.0, 0.0),
        (1.0, 0.0),
        (1.0, 0.5),
        (3.0, 0.5),
        (3.0, 0.5),
    ]
    .map(|(x, y)| Point2::new(x, y));
    let path = Path::try_new(pts.to_vec()).unwrap();
    let mut hint = 0;
    for k in -3..=45 {
        let s = k as f64 * 0.0625;
        assert_eq!(
            path.segment_at_from(s, &mut hint),
            path.segment_at(s),
            "s = {s}"
        );
        let p = Point2::new(s.sin() + 1.0, 0.3);
        let mut own = hint;
        assert_eq!(
            path.nearest_between_from(p, s, s + 0.4, &mut own),
            path.nearest_between(p, s, s + 0.4),
            "s = {s}"
        );
    }
    let mut ahead = 4;
    assert_eq!(path.segment_at_from(0.3, &mut ahead), path.segment_at(0.3));
    assert_eq!(ahead, 0);
}
