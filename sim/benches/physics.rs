//! Physics cost per fleet size: one rapier2d step of the whole world with every robot's wheel
//! model, the wheel model alone per robot, reading every robot's state at a control tick, and a
//! control tick's physics without and with the clearance sample, and a control tick's state
//! read-out without and with the task references the sim publishes (`TaskReferences::fill`)
//! for a fleet of trajectory tasks and of path tasks.
//! Two fleets: `configs/stress.toml`'s, sparse and all driving in free lanes (nothing sleeps,
//! nothing touches), and a packed pile (every robot pushing into its neighbours: one island of
//! contacts, the worst case of a jam).
//!
//!     cargo bench -p fleet-sim --bench physics
//!     FLEET_BENCH_SIZES=10000 cargo bench -p fleet-sim --bench physics -- physics_step
//!     cargo bench -p fleet-sim --bench physics --features parallel   # rapier's worker threads
//!
//! The step benches run with 1 and 2 physics worker threads (`timing.physics-threads`). Only
//! with the `parallel` feature (off by default: slower on 2 cores, BENCHMARKS.md) are they
//! rapier's workers; without it both are the sim's own thread, the baseline.
//!
//! Times are per call; the second line of each row is robots per second (divan's
//! ItemsCount), so the cost per robot is the time divided by N.

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use fleet_protocol::scenario::{self, Overrides, Task, Tracker};
use fleet_protocol::wire::{RobotState, RobotStatus};
use fleet_sim::reference::TaskReferences;
use fleet_sim::wheel::{self, BodyMotion, Drive};
use fleet_sim::world::FleetWorld;

fn main() {
    divan::main();
}

/// Fleet sizes: 1,000 / 5,000 / 10,000, or `FLEET_BENCH_SIZES=N,N,...`.
fn sizes() -> Vec<usize> {
    std::env::var("FLEET_BENCH_SIZES").map_or_else(
        |_| vec![1000, 5000, 10000],
        |v| {
            v.split(',')
                .map(|n| {
                    n.trim()
                        .parse()
                        .expect("FLEET_BENCH_SIZES: sizes such as 1000,10000")
                })
                .collect()
        },
    )
}

/// The stress scenario with `n` robots, its physics on `workers` threads.
fn stress_scenario(n: usize, workers: u32) -> scenario::ResolvedScenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/stress.toml");
    let overrides = Overrides {
        robots: Some(n),
        ..Default::default()
    };
    let mut s = scenario::load(path.as_ref(), &overrides).expect("configs/stress.toml");
    s.timing.physics_threads = workers;
    s
}

/// A world of `n` robots from the stress scenario, driving at 0.5 m/s for a second already
/// (accelerated, wheels at speed).
fn moving_world(n: usize, workers: u32) -> FleetWorld {
    let s = stress_scenario(n, workers);
    let mut world = FleetWorld::new(&s);
    for i in 0..n {
        world.set_command(i, 0.5, if i % 7 == 0 { 0.2 } else { 0.0 });
    }
    for _ in 0..200 {
        world.step();
    }
    world
}

/// Grid pitch of the pile: 2 cm more than the footprint's length, so that robots facing
/// along x or along y both fit.
const PILE_PITCH: f64 = 0.42;

/// A world of `n` robots packed on a square grid of [`PILE_PITCH`] around the arena's centre,
/// each facing the centre along x or y (whichever axis points at it more) and driving at
/// 0.5 m/s while turning at ±0.5 rad/s (a turning footprint reaches past the pitch, so each
/// presses on its side neighbours too), for two seconds already: one packed, pushing pile.
fn pile_world(n: usize, workers: u32) -> FleetWorld {
    let mut s = stress_scenario(n, workers);
    let side = (n as f64).sqrt().ceil() as usize;
    let offset = (side as f64 - 1.0) / 2.0;
    for (i, spec) in s.robots.iter_mut().enumerate() {
        let (x, y) = (
            ((i % side) as f64 - offset) * PILE_PITCH,
            ((i / side) as f64 - offset) * PILE_PITCH,
        );
        let theta = if x.abs() >= y.abs() {
            if x > 0.0 {
                std::f64::consts::PI
            } else {
                0.0
            }
        } else if y > 0.0 {
            -std::f64::consts::FRAC_PI_2
        } else {
            std::f64::consts::FRAC_PI_2
        };
        spec.start = scenario::Pose::new(x, y, theta);
    }
    let mut world = FleetWorld::new(&s);
    for i in 0..n {
        world.set_command(i, 0.5, if i % 3 == 0 { 0.5 } else { -0.5 });
    }
    for _ in 0..400 {
        world.step();
    }
    let mut states = vec![RobotState::default(); n];
    world.read_states(&mut states, &vec![false; n]);
    let touching = states
        .iter()
        .filter(|r| r.status == RobotStatus::Colliding as u32)
        .count();
    assert!(
        touching * 10 >= n * 9,
        "a pile: {touching} of {n} robots touch another"
    );
    world
}

/// Physics worker threads (`timing.physics-threads`).
const WORKERS: &[u32] = &[1, 2];

#[divan::bench(args = sizes(), consts = WORKERS, sample_count = 30, sample_size = 4)]
fn physics_step<const THREADS: u32>(bencher: Bencher, n: usize) {
    let mut world = moving_world(n, THREADS);
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| world.step());
}

#[divan::bench(args = sizes(), consts = WORKERS, sample_count = 30, sample_size = 4)]
fn physics_step_pile<const THREADS: u32>(bencher: Bencher, n: usize) {
    let mut world = pile_world(n, THREADS);
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| world.step());
}

/// A control tick's physics (4 steps) without and with the clearance sample the sim takes each
/// tick (`sample_clearances`): the difference is the sample's cost, side by side.
#[divan::bench(args = sizes(), consts = [false, true], sample_count = 30, sample_size = 2)]
fn control_tick<const SAMPLE: bool>(bencher: Bencher, n: usize) {
    let mut world = moving_world(n, 1);
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        for _ in 0..4 {
            world.step();
        }
        if SAMPLE {
            world.sample_clearances();
        }
    });
}

/// The same in the packed pile (every robot touching: the sample skips robots that touched).
#[divan::bench(args = sizes(), consts = [false, true], sample_count = 10, sample_size = 1)]
fn control_tick_pile<const SAMPLE: bool>(bencher: Bencher, n: usize) {
    let mut world = pile_world(n, 1);
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        for _ in 0..4 {
            world.step();
        }
        if SAMPLE {
            world.sample_clearances();
        }
    });
}

/// Lanes of the tracking fleets (m): each robot's straight 4 m from its start, 10 s at
/// 0.4 m/s, so that 10,000 references fit in memory (each sample is ≈ 100 bytes).
const LANE: f64 = 4.0;

/// The stress fleet of `n` robots, each tracking a straight `LANE` along x: a trajectory
/// (`kind` 1) or a path (2) at 0.4 m/s; park tasks (0) as the stress fleet has them, on the
/// same lanes.
fn tracking_scenario(n: usize, kind: u8) -> scenario::ResolvedScenario {
    let mut s = stress_scenario(n, 1);
    for spec in &mut s.robots {
        let goal = scenario::Pose::new(spec.start.x + LANE, spec.start.y, spec.start.theta);
        spec.task = match kind {
            0 => Task::Park { goal },
            1 => Task::Trajectory {
                goal,
                duration: LANE / 0.4,
                start_speed: 0.4,
                goal_speed: 0.4,
            },
            _ => Task::Path {
                waypoints: vec![[goal.x, goal.y]],
                speed: 0.4,
                tracker: Tracker::Flatness,
                park: None,
            },
        };
    }
    s
}

/// The sim's per-tick state work at 10,000 robots without (`KIND` 0, park tasks) and with the
/// references it publishes (1: trajectories, 2: paths): the read-out of every state, then
/// `TaskReferences::fill` (each robot's reference at the tick, a path's progress, the
/// referee's error). Compare with `control_tick` (the physics of the same tick) for its share
/// of the sim's time.
#[divan::bench(args = sizes(), consts = [0, 1, 2], sample_count = 30, sample_size = 4)]
fn state_with_references<const KIND: u8>(bencher: Bencher, n: usize) {
    let s = tracking_scenario(n, KIND);
    let mut references = TaskReferences::build(&s).expect("straight lanes stay in the arena");
    let mut world = FleetWorld::new(&s);
    for i in 0..n {
        world.set_command(i, 0.4, 0.0);
    }
    for _ in 0..200 {
        world.step();
    }
    let mut states = vec![RobotState::default(); n];
    let watchdog = vec![false; n];
    let mut tick = 50;
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        world.read_states(black_box(&mut states), &watchdog);
        references.fill(&mut states, tick);
        tick += 1;
    });
}

#[divan::bench(args = sizes(), sample_count = 30)]
fn read_states(bencher: Bencher, n: usize) {
    let world = moving_world(n, 1);
    let mut states = vec![RobotState::default(); n];
    let watchdog = vec![false; n];
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| world.read_states(black_box(&mut states), &watchdog));
}

#[divan::bench(sample_count = 100)]
fn wheel_model(bencher: Bencher) {
    let drive = Drive::new(10.0, [0.4, 0.36], 0.05, 0.3, 1.5, 0.8);
    let inputs: Vec<(BodyMotion, [f32; 2], [f32; 2])> = (0..1000)
        .map(|i| {
            let f = i as f32 / 1000.0;
            let motion = BodyMotion {
                forward: 0.5 * f,
                lateral: 0.01 * (f - 0.5),
                yaw_rate: f - 0.5,
            };
            (
                motion,
                [9.0 * f, 10.0 * f],
                drive.wheel_setpoints(0.5, 1.0 - 2.0 * f),
            )
        })
        .collect();
    bencher
        .counter(ItemsCount::new(inputs.len()))
        .bench_local(|| {
            for (motion, spin, setpoint) in &inputs {
                black_box(wheel::solve(
                    &drive,
                    black_box(*motion),
                    *spin,
                    *setpoint,
                    1.0 / 200.0,
                ));
            }
        });
}
