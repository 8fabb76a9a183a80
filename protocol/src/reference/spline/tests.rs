use super::*;

fn pt(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

fn waypoints() -> Vec<Point2<f64>> {
    vec![pt(2.0, 0.5), pt(3.0, 2.0), pt(1.5, 3.0), pt(0.0, 2.5)]
}

fn spline(tangent: StartTangent) -> Spline {
    Spline::through(pt(0.0, 0.0), &waypoints(), tangent).unwrap()
}

#[test]
fn passes_through_the_start_and_every_waypoint() {
    for tangent in [StartTangent::Natural, StartTangent::Heading(0.4)] {
        let s = spline(tangent);
        let knots: Vec<_> = std::iter::once(pt(0.0, 0.0)).chain(waypoints()).collect();
        for (p, &u) in knots.iter().zip(&s.u) {
            assert!((s.eval(u).0 - p).norm() < 1e-12, "{p} at u = {u}");
        }
    }
}

#[test]
fn is_c2_at_the_interior_knots_and_natural_at_the_ends() {
    for tangent in [StartTangent::Natural, StartTangent::Heading(-1.0)] {
        let s = spline(tangent);
        for &u in &s.u[1..s.u.len() - 1] {
            let (l, r) = (s.eval(u - 1e-9), s.eval(u + 1e-9));
            assert!(
                (l.1 - r.1).norm() < 1e-7 && (l.2 - r.2).norm() < 1e-7,
                "at u = {u}"
            );
        }
        assert!(s.eval(s.parameter_length()).2.norm() < 1e-12);
    }
    assert!(spline(StartTangent::Natural).eval(0.0).2.norm() < 1e-12);
}

#[test]
fn a_heading_start_leaves_along_the_heading() {
    let theta = 2.5; // facing away from the first waypoint
    let d = spline(StartTangent::Heading(theta)).eval(0.0).1;
    assert!(
        (d - Vector2::new(theta.cos(), theta.sin())).norm() < 1e-12,
        "{d}"
    );
    let r = spline(StartTangent::Heading(theta))
        .reference(0.3, 0.01)
        .unwrap();
    assert!((r.first().theta - theta).abs() < 1e-9);
}

#[test]
fn one_waypoint_gives_the_straight_segment() {
    let s = Spline::through(pt(1.0, 1.0), &[pt(4.0, 5.0)], StartTangent::Natural).unwrap();
    assert!((s.arc_length() - 5.0).abs() < 1e-12);
    let (p, _, dd) = s.eval(2.0);
    assert!((p - pt(2.2, 2.6)).norm() < 1e-12 && dd.norm() < 1e-12);
}

#[test]
fn arc_length_matches_a_dense_polyline_and_inverts() {
    let s = spline(StartTangent::Heading(0.0));
    let n = 200_000;
    let dense: f64 = (0..n)
        .map(|k| {
            let u = |k: usize| s.parameter_length() * k as f64 / n as f64;
            (s.eval(u(k + 1)).0 - s.eval(u(k)).0).norm()
        })
        .sum();
    assert!(
        (s.arc_length() - dense).abs() < 1e-8,
        "{} vs {dense}",
        s.arc_length()
    );
    for k in 0..=50 {
        let target = s.arc_length() * k as f64 / 50.0;
        let u = s.parameter_at(target);
        // Integrate back from the start of u's piece of the table.
        let k = (0..s.arc.len() - 1)
            .rev()
            .find(|&k| s.piece_start(k) <= u)
            .unwrap();
        let back = s.arc[k] + s.integrate(s.piece_start(k), u);
        assert!(
            (back - target).abs() < 1e-10,
            "s = {target}: u = {u} gives {back}"
        );
    }
}

#[test]
fn reference_drives_the_path_at_the_cruise_speed() {
    let speed = 0.4;
    let s = spline(StartTangent::Heading(0.0));
    let r = s.reference(speed, 0.01).unwrap();
    assert!((r.duration() - s.arc_length() / speed).abs() < 1e-12);
    assert!((r.first().position() - pt(0.0, 0.0)).norm() < 1e-12);
    assert!((r.last().position() - pt(0.0, 2.5)).norm() < 1e-9);
    for p in r.samples() {
        assert!((p.v - speed).abs() < 1e-9, "{p:?}");
        // No tangential acceleration: ṗ · p̈ = 0.
        assert!((p.vx * p.ax + p.vy * p.ay).abs() < 1e-9, "{p:?}");
    }
    // s(t) = speed·t: consecutive samples are speed·dt apart along the path (chord ≤ arc).
    let dt = r.dt();
    for w in r.samples().windows(2) {
        let chord = (w[1].position() - w[0].position()).norm();
        assert!(
            chord <= speed * dt + 1e-12 && chord > speed * dt * (1.0 - 1e-4),
            "{chord}"
        );
    }
    for wp in waypoints() {
        assert!(r.nearest(wp).distance < 1e-5, "{wp}");
    }
}

#[test]
fn reference_derivatives_are_consistent_with_the_positions() {
    let r = spline(StartTangent::Natural).reference(0.5, 0.01).unwrap();
    let (s, dt) = (r.samples(), r.dt());
    for k in 1..s.len() - 1 {
        let fd_v = (s[k + 1].position() - s[k - 1].position()) / (2.0 * dt);
        let fd_a = (s[k + 1].velocity() - s[k - 1].velocity()) / (2.0 * dt);
        let a = Vector2::new(s[k].ax, s[k].ay);
        // Central differences are O(dt²) (worst here 6e-6 and 4e-4): the spline's third
        // derivative jumps at the knots, so the acceleration has kinks there.
        assert!((fd_v - s[k].velocity()).norm() < 1e-5, "k = {k}");
        assert!((fd_a - a).norm() < 1e-3, "k = {k}: {fd_a} vs {a}");
    }
}

#[test]
fn invalid_input_is_refused() {
    let o = pt(0.0, 0.0);
    assert_eq!(
        Spline::through(o, &[], StartTangent::Natural),
        Err(SplineError::NoWaypoints)
    );
    assert_eq!(
        Spline::through(o, &[o, pt(1.0, 0.0)], StartTangent::Natural),
        Err(SplineError::DuplicatePoint { index: 1 })
    );
    assert_eq!(
        Spline::through(o, &[pt(1.0, 0.0), pt(1.0, 0.0)], StartTangent::Natural),
        Err(SplineError::DuplicatePoint { index: 2 })
    );
    assert_eq!(
        Spline::through(o, &[pt(f64::NAN, 0.0)], StartTangent::Natural),
        Err(SplineError::NonFinite)
    );
    assert_eq!(
        Spline::through(o, &[pt(1.0, 0.0)], StartTangent::Heading(f64::INFINITY)),
        Err(SplineError::NonFinite)
    );
    let s = spline(StartTangent::Natural);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(s.reference(bad, 0.01), Err(SplineError::BadSpeed));
    }
    assert_eq!(
        s.reference(1.0, 0.0),
        Err(SplineError::Sampling(SamplingError::BadTimeStep))
    );
    // A waypoint revisited later (not consecutively) is fine: a loop.
    assert!(Spline::through(o, &[pt(1.0, 0.0), pt(1.0, 1.0), o], StartTangent::Natural).is_ok());
}
