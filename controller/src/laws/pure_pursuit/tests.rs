use std::f64::consts::PI;

use super::*;
use crate::laws::unicycle::step;

const LIMITS: Limits = Limits {
    v_max: 0.5,
    omega_max: 1.0,
};
const DT: f64 = 0.02;

fn line(length: f64, spacing: f64) -> Path {
    let n = (length / spacing).round() as usize;
    Path::try_new(
        (0..=n)
            .map(|k| Point2::new(k as f64 * spacing, 0.0))
            .collect(),
    )
    .unwrap()
}

/// Counter-clockwise circle of radius r about the origin from (r, 0), `turns` times round.
fn circle(r: f64, turns: f64) -> Path {
    let n = (turns * 2.0 * PI * r / 0.04).round() as usize;
    let step = turns * 2.0 * PI / n as f64;
    Path::try_new(
        (0..=n)
            .map(|k| Point2::new(r * (k as f64 * step).cos(), r * (k as f64 * step).sin()))
            .collect(),
    )
    .unwrap()
}

/// Runs the ideal unicycle under pure pursuit until arrival or `seconds`; checks every command
/// and that progress never decreases. Returns the poses, the outputs and whether it arrived.
fn run(
    path: &Path,
    start: Pose,
    params: PursuitParams,
    seconds: f64,
) -> (Vec<Pose>, Vec<PursuitOutput>, bool) {
    let mut law = PurePursuit::new(params);
    let mut pose = start;
    let (mut poses, mut outputs) = (vec![pose], Vec::new());
    for _ in 0..(seconds / DT) as usize {
        let before = law.state().progress;
        let out = law.update(path, pose, &LIMITS);
        assert!(
            out.command.is_finite() && out.curvature.is_finite(),
            "{pose:?}: {out:?}"
        );
        assert!(out.command.v.abs() <= LIMITS.v_max && out.command.omega.abs() <= LIMITS.omega_max);
        assert!(law.state().progress >= before);
        outputs.push(out);
        if out.status == PursuitStatus::Arrived {
            return (poses, outputs, true);
        }
        pose = step(pose, out.command, DT);
        poses.push(pose);
    }
    (poses, outputs, false)
}

#[test]
fn converges_onto_a_straight_line_and_arrives() {
    let path = line(10.0, 0.1);
    for start in [
        Pose::new(0.0, 0.5, 0.0),
        Pose::new(0.0, -0.5, 0.6),
        Pose::new(0.5, 0.3, -1.2),
    ] {
        let (poses, outputs, arrived) = run(&path, start, PursuitParams::default(), 60.0);
        assert!(arrived, "from {start:?}: ended at {:?}", poses.last());
        let end = poses.last().unwrap();
        assert!((end.x - 10.0).abs() < 0.06 && end.y.abs() < 0.01, "{end:?}");
        for p in poses.iter().filter(|p| p.x > 4.0) {
            assert!(p.y.abs() < 0.01, "from {start:?}: {p:?}");
        }
        // Cruise speed in the middle, slowed towards the end but not below min_speed.
        assert!(outputs.iter().any(|o| (o.command.v - 0.4).abs() < 1e-12));
        let last = outputs[outputs.len() - 2].command.v;
        assert!((0.05..0.1).contains(&last), "{last}");
    }
}

#[test]
fn follows_a_circle_with_small_error_and_omega_v_over_r() {
    let r = 2.0;
    let path = circle(r, 1.25);
    for start in [
        Pose::new(r, 0.0, PI / 2.0),
        Pose::new(r + 0.3, 0.0, PI / 2.0 + 0.3),
    ] {
        let (poses, outputs, arrived) = run(&path, start, PursuitParams::default(), 60.0);
        // All 1.25 turns (15.7 m at ≤ 0.4 m/s), not stopped where the path passes its own end.
        assert!(
            arrived && outputs.len() as f64 * DT > 39.0,
            "{} s, {:?}",
            outputs.len() as f64 * DT,
            poses.last()
        );
        let end = poses.last().unwrap();
        assert!(
            (end.x.powi(2) + (end.y - r).powi(2)).sqrt() < 0.06,
            "{end:?}"
        );
        // After 10 s (the lateral error decays with time constant ≈ L_d/V = 1.5 s, and ω
        // carries ~2 y/L_d² · V of correction until it has), and before the approach to the
        // end: on the circle, ω = V/R.
        let steady = (10.0 / DT) as usize..outputs.len() - (2.0 / DT) as usize;
        for k in steady {
            let p = poses[k];
            let radial = ((p.x * p.x + p.y * p.y).sqrt() - r).abs();
            assert!(
                radial < 0.05,
                "from {start:?}, step {k}: {radial} m off at {p:?}"
            );
            let c = outputs[k].command;
            assert!(
                (c.omega - c.v / r).abs() < 0.02 * c.v / r,
                "step {k}: {c:?}"
            );
        }
    }
}

#[test]
fn the_lookahead_point_is_at_the_lookahead_distance() {
    let path = line(10.0, 0.5);
    let mut law = PurePursuit::new(PursuitParams::default());
    let out = law.update(&path, Pose::new(2.0, 0.3, 0.0), &LIMITS);
    let d = (out.lookahead_point - Point2::new(2.0, 0.3)).norm();
    assert!(
        (d - 0.6).abs() < 1e-12 && out.lookahead_point.y == 0.0,
        "{out:?}"
    );
    assert!((out.lookahead_point.x - (2.0 + (0.36f64 - 0.09).sqrt())).abs() < 1e-12);
    // κ = 2 y_r / L_d², to the right.
    assert!((out.curvature - 2.0 * (-0.3) / 0.36).abs() < 1e-12);
    // Farther than L_d from the path: head for the closest point.
    let far = law.update(&path, Pose::new(4.0, 2.0, 0.0), &LIMITS);
    assert!(
        (far.lookahead_point - Point2::new(4.0, 0.0)).norm() < 1e-12,
        "{far:?}"
    );
    // Near the end: the last point. (A new controller looks for the robot within
    // search_distance of the path's start; `starting_at` finds it anywhere.)
    let robot = Pose::new(9.7, 0.0, 0.0);
    let lost = PurePursuit::new(PursuitParams::default()).update(&path, robot, &LIMITS);
    assert_eq!(lost.closest.point, Point2::new(2.0, 0.0));
    let near = PurePursuit::starting_at(PursuitParams::default(), &path, robot)
        .update(&path, robot, &LIMITS);
    assert_eq!(near.lookahead_point, Point2::new(10.0, 0.0));
    assert!((near.closest.arc_length - 9.7).abs() < 1e-12);
}

#[test]
fn speed_is_regulated_on_tight_curves_and_near_the_end() {
    let p = PursuitParams::default();
    let wide = Limits {
        v_max: 1.0,
        omega_max: 10.0,
    };
    assert_eq!(regulated_speed(&p, 0.5, 10.0, &wide), 0.4);
    // R = 0.45 < R_min = 0.9: half speed.
    assert!((regulated_speed(&p, 1.0 / 0.45, 10.0, &wide) - 0.2).abs() < 1e-12);
    // 0.3 m left of 0.6: half speed; 0.01 m left: min_speed.
    assert!((regulated_speed(&p, 0.0, 0.3, &wide) - 0.2).abs() < 1e-12);
    assert_eq!(regulated_speed(&p, 0.0, 0.01, &wide), 0.05);
    // κ = 4 (R = 0.25): the curvature regulation gives 0.4·0.25/0.9 = 0.111, below the
    // ω_max/κ = 0.25 that would keep the curvature, so it wins; with the regulation off (and a
    // faster cruise) ω_max/κ does.
    assert!((regulated_speed(&p, 4.0, 10.0, &LIMITS) - 0.4 * 0.25 / 0.9).abs() < 1e-12);
    let fast = PursuitParams {
        cruise_speed: 2.0,
        min_radius: 0.0,
        ..p
    };
    assert!((regulated_speed(&fast, 4.0, 10.0, &LIMITS) - 0.25).abs() < 1e-12);
    assert_eq!(regulated_speed(&fast, 0.0, 10.0, &LIMITS), 0.5);
}

#[test]
fn progress_is_monotone_on_a_hairpin_and_survives_a_swap() {
    // Out along y = 0 to x = 3, round, and back along y = 0.4: the return leg passes within
    // 0.4 m of the way out, and the closest point must stay on the leg being driven.
    let mut pts: Vec<_> = (0..=30).map(|k| Point2::new(k as f64 * 0.1, 0.0)).collect();
    pts.extend((1..20).map(|k| {
        let a = -PI / 2.0 + PI * k as f64 / 20.0;
        Point2::new(3.0 + 0.2 * a.cos(), 0.2 + 0.2 * a.sin())
    }));
    pts.extend((0..=30).map(|k| Point2::new(3.0 - k as f64 * 0.1, 0.4)));
    let path = Path::try_new(pts).unwrap();
    let params = PursuitParams {
        lookahead: 0.3,
        ..PursuitParams::default()
    };
    let (poses, outputs, arrived) = run(&path, Pose::new(0.0, 0.0, 0.0), params, 60.0);
    assert!(arrived, "{:?}", poses.last());
    assert!((poses.last().unwrap().x).abs() < 0.1, "{:?}", poses.last());
    let half = outputs.len() * 3 / 4;
    assert!(
        outputs[half].closest.arc_length > 3.5,
        "on the way back: {:?}",
        outputs[half].closest
    );
    // Freeze halfway and thaw into a new controller: the same commands from there on.
    let mut a = PurePursuit::new(params);
    let mut b = None;
    let mut pose = Pose::new(0.0, 0.0, 0.0);
    for k in 0..outputs.len() {
        if k == outputs.len() / 2 {
            b = Some(PurePursuit::from_state(params, a.state()));
        }
        let out = a.update(&path, pose, &LIMITS);
        if let Some(b) = b.as_mut() {
            assert_eq!(b.update(&path, pose, &LIMITS), out, "step {k}");
        }
        pose = step(pose, out.command, DT);
    }
}

#[test]
fn degenerate_input_gives_no_nan() {
    let mut law = PurePursuit::new(PursuitParams::default());
    let path = line(2.0, 0.1);
    for pose in [
        Pose::new(f64::NAN, 0.0, 0.0),
        Pose::new(0.0, 0.0, f64::INFINITY),
    ] {
        assert_eq!(law.update(&path, pose, &LIMITS).command, Command::ZERO);
    }
    assert_eq!(law.state().progress, 0.0);
    // A one-point path: drive to it, arrive on it.
    let dot = Path::try_new(vec![Point2::new(1.0, 0.0)]).unwrap();
    let (poses, _, arrived) = run(
        &dot,
        Pose::new(0.0, 0.5, 0.0),
        PursuitParams::default(),
        30.0,
    );
    assert!(
        arrived && (poses.last().unwrap().x - 1.0).abs() < 0.1,
        "{:?}",
        poses.last()
    );
    // On the look-ahead point itself (robot on the last point): arrived, zero command.
    let out = law.update(&path, Pose::new(2.0, 0.0, 0.0), &LIMITS);
    assert_eq!(
        (out.status, out.command),
        (PursuitStatus::Arrived, Command::ZERO)
    );
    // A state that is not finite is reset to the start.
    assert_eq!(
        PurePursuit::from_state(
            PursuitParams::default(),
            PursuitState { progress: f64::NAN }
        )
        .state()
        .progress,
        0.0
    );
}
