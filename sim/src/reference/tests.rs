use super::*;
use fleet_protocol::scenario::{self, Overrides};

fn config(name: &str) -> ResolvedScenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../configs")
        .join(name);
    scenario::load(&path, &Overrides::default()).unwrap()
}

/// States at the given positions, the rest default (no reference yet).
fn states_at(points: &[[f64; 2]]) -> Vec<RobotState> {
    points
        .iter()
        .map(|p| RobotState {
            x: p[0],
            y: p[1],
            ..Default::default()
        })
        .collect()
}

/// What the sim publishes is the reference every controller can build, sampled at the tick's
/// time, bit for bit (the built-in controller samples its own copy the same way).
#[test]
fn the_published_reference_is_the_tasks_own_bit_for_bit() {
    let s = config("lawnmower.toml");
    let mut refs = TaskReferences::build(&s).unwrap();
    let own: Vec<Reference> = s
        .robots
        .iter()
        .map(|r| reference::build(r, &s).unwrap().unwrap())
        .collect();
    let mut states = states_at(&[[0.0, 0.0], [0.0, 0.0]]);
    for tick in [0u64, 1, 7, 333, 100_000] {
        refs.fill(&mut states, tick);
        let t = tick as f64 * s.timing.control_dt();
        for (st, r) in states.iter().zip(&own) {
            let p = r.sample(t);
            let published = st.reference().unwrap();
            assert_eq!(
                [
                    published.x,
                    published.y,
                    published.theta,
                    published.v,
                    published.omega
                ]
                .map(f64::to_bits),
                [p.x, p.y, p.theta, p.v, p.omega].map(f64::to_bits),
                "tick {tick}"
            );
        }
    }
}

/// The flat derivatives rebuilt from (θ, V, ω, dV/dt) are the reference's own.
#[test]
fn the_published_speeds_and_acceleration_give_the_flat_derivatives() {
    let s = config("course.toml");
    let r = reference::build(&s.robots[0], &s).unwrap().unwrap();
    let mut refs = TaskReferences::build(&s).unwrap();
    let mut states = states_at(&[[0.0, 0.0]]);
    for tick in [3u64, 250, 600] {
        refs.fill(&mut states, tick);
        let p = r.sample(tick as f64 * s.timing.control_dt());
        let (v, a) = states[0].reference().unwrap().flat_derivatives();
        for (got, want) in [v[0], v[1], a[0], a[1]]
            .iter()
            .zip([p.vx, p.vy, p.ax, p.ay])
        {
            assert!((got - want).abs() < 1e-9, "tick {tick}: {got} vs {want}");
        }
    }
}

#[test]
fn a_trajectory_robot_is_measured_against_the_reference_at_the_same_time() {
    let s = config("course.toml");
    let r = reference::build(&s.robots[0], &s).unwrap().unwrap();
    let mut refs = TaskReferences::build(&s).unwrap();
    let dt = s.timing.control_dt();
    let ticks = (r.duration() / dt).floor() as u64;
    // On the reference for the first half, 0.5 m beside it for the second.
    for tick in 0..=ticks + 100 {
        let p = r.sample(tick as f64 * dt);
        let off = if tick > ticks / 2 { 0.5 } else { 0.0 };
        let mut states = states_at(&[[p.x + off, p.y]]);
        refs.fill(&mut states, tick);
    }
    let e = refs.error(0).unwrap();
    // Measured until the reference comes within switch-distance of its end.
    let arcs = r.path().arc_lengths();
    let measured = (0..=ticks)
        .take_while(|&k| {
            let i = ((k as f64 * dt / r.dt()).floor() as usize).min(arcs.len() - 1);
            arcs[i] <= r.length() - s.tracking.switch_distance
        })
        .count() as u64;
    assert!(
        measured > ticks / 2 + 10 && measured < ticks,
        "{measured} of {ticks}"
    );
    assert_eq!(e.samples, measured);
    assert!((e.max - 0.5).abs() < 1e-12 && (e.last - 0.5).abs() < 1e-12);
    let off = (measured - (ticks / 2 + 1)) as f64 / measured as f64;
    assert!((e.rms() - 0.5 * off.sqrt()).abs() < 1e-9, "{}", e.rms());
    assert_eq!(refs.progress(0), None);
}

/// A robot that drives straight to its goal is far from its trajectory's reference: the
/// referee says so whatever a controller reports.
#[test]
fn ignoring_the_trajectory_costs_metres() {
    let s = config("course.toml");
    let mut refs = TaskReferences::build(&s).unwrap();
    let goal = s.robots[0].task.final_goal();
    let dt = s.timing.control_dt();
    let duration = refs.duration(0).unwrap();
    let ticks = (duration / dt) as u64;
    for tick in 0..=ticks {
        // Along the straight line from start to goal, in a third of the time.
        let f = (tick as f64 * 3.0 / ticks as f64).min(1.0);
        let mut states = states_at(&[[goal.x * f, goal.y * f]]);
        refs.fill(&mut states, tick);
    }
    assert!(refs.error(0).unwrap().max > 1.0, "{:?}", refs.error(0));
}

#[test]
fn path_progress_never_decreases_and_the_error_is_the_distance_to_the_path() {
    let s = config("lawnmower.toml");
    let r = reference::build(&s.robots[0], &s).unwrap().unwrap();
    let mut refs = TaskReferences::build(&s).unwrap();
    let samples = r.samples();
    let mut last = 0.0;
    // Along the path, 0.2 m to one side (the lanes are 1.5 m apart: never nearer another).
    for (tick, p) in samples.iter().enumerate().step_by(5) {
        let (sn, cs) = p.theta.sin_cos();
        let mut states = states_at(&[[p.x - 0.2 * sn, p.y + 0.2 * cs], [0.0, 0.0]]);
        refs.fill(&mut states, tick as u64);
        let (progress, point) = states[0].path_point().unwrap();
        assert!(progress >= last, "progress went back at tick {tick}");
        last = progress;
        let d = (states[0].x - point[0]).hypot(states[0].y - point[1]);
        assert!((d - 0.2).abs() < 0.01, "tick {tick}: {d}");
    }
    assert!(last > 0.95 * r.length(), "{last} of {}", r.length());
    let e = refs.error(0).unwrap();
    assert!((e.max - 0.2).abs() < 0.01 && e.samples > 10, "{e:?}");
}

#[test]
fn a_park_task_has_no_reference() {
    let s = config("demo.toml");
    let mut refs = TaskReferences::build(&s).unwrap();
    assert!(!refs.any());
    let mut states = states_at(&vec![[1.0, 1.0]; s.robots.len()]);
    refs.fill(&mut states, 10);
    assert!(states
        .iter()
        .all(|st| st.reference().is_none() && st.path_point().is_none()));
    assert!(refs.error(0).is_none());
}
