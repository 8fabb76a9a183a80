//! Physics cost per fleet size: one rapier2d step of the whole world with every robot's wheel
//! model, the wheel model alone per robot, and reading every robot's state at a control tick.
//! The fleet is `configs/stress.toml`'s: sparse, all driving (nothing sleeps).
//!
//!     cargo bench -p fleet-sim --bench physics
//!
//! Times are per call; the second line of each row is robots per second (divan's
//! ItemsCount), so the cost per robot is the time divided by N.

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use fleet_protocol::scenario::{self, Overrides};
use fleet_protocol::wire::RobotState;
use fleet_sim::wheel::{self, BodyMotion, Drive};
use fleet_sim::world::FleetWorld;

fn main() {
    divan::main();
}

const SIZES: &[usize] = &[1000, 5000, 10000];

/// A world of `n` robots from the stress scenario, driving at 0.5 m/s for a second already
/// (accelerated, wheels at speed).
fn moving_world(n: usize) -> FleetWorld {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/stress.toml");
    let overrides = Overrides {
        robots: Some(n),
        ..Default::default()
    };
    let s = scenario::load(path.as_ref(), &overrides).expect("configs/stress.toml");
    let mut world = FleetWorld::new(&s);
    for i in 0..n {
        world.set_command(i, 0.5, if i % 7 == 0 { 0.2 } else { 0.0 });
    }
    for _ in 0..200 {
        world.step();
    }
    world
}

#[divan::bench(args = SIZES, sample_count = 30, sample_size = 4)]
fn physics_step(bencher: Bencher, n: usize) {
    let mut world = moving_world(n);
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| world.step());
}

#[divan::bench(args = SIZES, sample_count = 30)]
fn read_states(bencher: Bencher, n: usize) {
    let world = moving_world(n);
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
