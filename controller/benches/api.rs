//! What the controller API adds to a tick at 10,000 robots: the runtime presets every command
//! of the loaned sample to a stop before it hands the slice to `step` (`preset_stops`), beside
//! the built-in controller's own `step` on the same fleet (`builtin_step`: the stress fleet's
//! park tasks, every robot still driving). The reported time is one tick of the whole fleet;
//! `builtin_step_half_group` is one of two controller groups' `step` (the even ids: half the
//! robots) on the whole fleet's states.
//!
//! Run: `cargo bench -p fleet-controller --bench api`.

use std::hint::black_box;
use std::path::Path;

use divan::counter::ItemsCount;
use divan::Bencher;
use fleet_api::{Controller, Fleet, GroupInfo, RobotCommand, RobotState, Tick};
use fleet_controller::builtin::Builtin;
use fleet_protocol::scenario::{self, Overrides};

const ROBOTS: usize = 10_000;

fn main() {
    divan::main();
}

fn stress_fleet() -> Fleet {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/stress.toml");
    let overrides = Overrides {
        robots: Some(ROBOTS),
        ..Default::default()
    };
    Fleet::of(&scenario::load(&file, &overrides).expect("configs/stress.toml"))
}

#[divan::bench]
fn preset_stops(bencher: Bencher) {
    let stop = RobotCommand::parking(0.0, 0.0, false);
    let mut commands = vec![RobotCommand::default(); ROBOTS];
    bencher.counter(ItemsCount::new(ROBOTS)).bench_local(|| {
        for command in commands.iter_mut() {
            *command = stop;
        }
        black_box(&mut commands);
    });
}

#[divan::bench]
fn builtin_step(bencher: Bencher) {
    let fleet = stress_fleet();
    let mut controller = Builtin::new(&fleet).unwrap();
    let states: Vec<RobotState> = fleet
        .robots
        .iter()
        .map(|r| RobotState {
            x: r.start.x,
            y: r.start.y,
            theta: r.start.theta,
            ..Default::default()
        })
        .collect();
    let mut commands = vec![RobotCommand::default(); ROBOTS];
    let group = GroupInfo::whole_fleet(&fleet);
    let mut tick = 0u64;
    bencher.counter(ItemsCount::new(ROBOTS)).bench_local(|| {
        tick += 1;
        let t = Tick {
            tick,
            time: tick as f64 * fleet.timing.control_dt(),
            fleet: &fleet,
            states: &states,
            group: &group,
        };
        controller.step(&t, &mut commands);
        black_box(&mut commands);
    });
}

#[divan::bench]
fn builtin_step_half_group(bencher: Bencher) {
    let fleet = stress_fleet();
    let group = GroupInfo {
        name: "even".into(),
        index: 0,
        robots: (0..ROBOTS).step_by(2).collect(),
    };
    let mut controller = Builtin::for_robots(&fleet, group.robots.clone()).unwrap();
    let states: Vec<RobotState> = fleet
        .robots
        .iter()
        .map(|r| RobotState {
            x: r.start.x,
            y: r.start.y,
            theta: r.start.theta,
            ..Default::default()
        })
        .collect();
    let mut commands = vec![RobotCommand::default(); group.robots.len()];
    let mut tick = 0u64;
    bencher
        .counter(ItemsCount::new(group.robots.len()))
        .bench_local(|| {
            tick += 1;
            let t = Tick {
                tick,
                time: tick as f64 * fleet.timing.control_dt(),
                fleet: &fleet,
                states: &states,
                group: &group,
            };
            controller.step(&t, &mut commands);
            black_box(&mut commands);
        });
}
