//! What avoidance costs per tick for fleets of 1000 and 10000 robots, and the per-robot ORCA
//! solve of the direct implementation (`fleet_controller::avoidance`) beside `dodgy_2d` 0.5's
//! `Agent::compute_avoiding_velocity` on the same neighbours.
//!
//! The fleet: robots on a 1.2 m grid (a dense crowd: about 20 neighbours within reach of the
//! default 2 s horizon, the 10 nearest considered), headings by the golden angle, each moving
//! at 0.4 m/s along its heading and preferring 0.5 m/s straight on, so nearly every robot is
//! constrained and solves.
//!
//! - `apply`: [`Avoidance::apply`], the whole layer for one tick (grid, walls, neighbours,
//!   half-planes, solve, (V, ω)): what the built-in controller adds per tick.
//! - `apply_to_half`: [`Avoidance::apply_to`] for one of two controller groups (half the
//!   robots) among the whole fleet: what one group's controller adds per tick.
//! - `grid`: building the neighbour grid and finding every robot's 10 nearest within reach.
//! - `solve_direct` / `solve_dodgy`: the per-robot solve alone over precomputed neighbour lists
//!   (half-planes and linear program; no walls), f64 vs dodgy_2d's f32.
//!
//! Run: `cargo bench -p fleet-controller --bench avoidance`.

use std::borrow::Cow;
use std::hint::black_box;

use divan::counter::ItemsCount;
use divan::Bencher;
use fleet_controller::avoidance::grid::NeighbourGrid;
use fleet_controller::avoidance::lp::{self, Line, V2};
use fleet_controller::avoidance::orca::{self, Body};
use fleet_controller::avoidance::{self, Avoidance, RobotProfile, Statics};
use fleet_controller::laws::Command;
use fleet_protocol::reference::Limits;
use fleet_protocol::scenario::{AvoidanceSettings, World};
use fleet_protocol::wire::RobotState;

fn main() {
    divan::main();
}

const SIZES: [usize; 2] = [1000, 10000];
const SPACING: f64 = 1.2;
const RADIUS: f64 = 0.32;
const HORIZON: f64 = 2.0;
const DT: f64 = 0.02;
const NEIGHBOURS: usize = 10;
const V_MAX: f64 = 0.5;

struct Crowd {
    states: Vec<RobotState>,
    preferred: Vec<Command>,
    world: World,
}

fn crowd(n: usize) -> Crowd {
    let cols = (n as f64).sqrt().ceil() as usize;
    let half = 0.5 * cols as f64 * SPACING;
    let states = (0..n)
        .map(|i| {
            let theta = (i as f64 * 2.399_963_229_728_653).rem_euclid(std::f64::consts::TAU);
            RobotState {
                x: (i % cols) as f64 * SPACING - half + 0.5 * SPACING,
                y: (i / cols) as f64 * SPACING - half + 0.5 * SPACING,
                theta,
                v: 0.4,
                ..Default::default()
            }
        })
        .collect();
    Crowd {
        states,
        preferred: vec![Command::new(V_MAX, 0.0); n],
        world: World {
            size: [2.0 * half + 2.0, 2.0 * half + 2.0],
            friction: 0.8,
            obstacles: vec![],
        },
    }
}

fn layer(c: &Crowd) -> Avoidance {
    let robots = c
        .states
        .iter()
        .map(|s| RobotProfile {
            radius: RADIUS,
            body: RADIUS - AvoidanceSettings::RADIUS_MARGIN,
            limits: Limits {
                v_max: V_MAX,
                omega_max: 1.0,
            },
            goal: V2::new(s.x + 100.0 * s.theta.cos(), s.y + 100.0 * s.theta.sin()),
        })
        .collect();
    let settings = AvoidanceSettings {
        enabled: true,
        ..AvoidanceSettings::DEFAULT
    };
    Avoidance::new(robots, Statics::of(&c.world), settings, DT)
}

fn bodies(c: &Crowd) -> Vec<Body> {
    c.states
        .iter()
        .map(|s| Body {
            position: V2::new(s.x, s.y),
            velocity: s.v * V2::new(s.theta.cos(), s.theta.sin()),
        })
        .collect()
}

/// Every robot's 10 nearest within reach, through the grid.
fn neighbours(grid: &mut NeighbourGrid, bodies: &[Body]) -> Vec<Vec<usize>> {
    let reach = HORIZON * 2.0 * V_MAX + 2.0 * RADIUS;
    let positions: Vec<V2> = bodies.iter().map(|b| b.position).collect();
    grid.build(&positions, reach);
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut near: Vec<(f64, usize)> = Vec::new();
            grid.for_each_around(*p, |j| {
                let d2 = (positions[j] - p).norm_squared();
                if j != i && d2 < reach * reach {
                    near.push((d2, j));
                }
            });
            near.sort_by(|a, b| a.partial_cmp(b).unwrap());
            near.truncate(NEIGHBOURS);
            near.into_iter().map(|(_, j)| j).collect()
        })
        .collect()
}

#[divan::bench(args = SIZES)]
fn apply(bencher: Bencher, n: usize) {
    let c = crowd(n);
    let mut a = layer(&c);
    let mut out = vec![Command::ZERO; n];
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| a.apply(black_box(&c.states), &c.preferred, &mut out));
}

/// One of two controller groups (the even ids: half the fleet) among the whole fleet: what a
/// group's controller adds per tick (the grid is still the whole fleet's).
#[divan::bench(args = SIZES)]
fn apply_to_half(bencher: Bencher, n: usize) {
    let c = crowd(n);
    let mut a = layer(&c);
    let robots: Vec<usize> = (0..n).step_by(2).collect();
    let preferred: Vec<Command> = robots.iter().map(|&i| c.preferred[i]).collect();
    let mut out = vec![Command::ZERO; robots.len()];
    bencher
        .counter(ItemsCount::new(robots.len()))
        .bench_local(|| a.apply_to(black_box(&c.states), &robots, &preferred, &mut out));
}

#[divan::bench(args = SIZES)]
fn grid(bencher: Bencher, n: usize) {
    let b = bodies(&crowd(n));
    let mut g = NeighbourGrid::default();
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| neighbours(&mut g, black_box(&b)));
}

#[divan::bench(args = SIZES)]
fn solve_direct(bencher: Bencher, n: usize) {
    let b = bodies(&crowd(n));
    let near = neighbours(&mut NeighbourGrid::default(), &b);
    let (mut lines, mut scratch): (Vec<Line>, Vec<Line>) = (Vec::new(), Vec::new());
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        let mut sum = V2::zeros();
        for (i, me) in b.iter().enumerate() {
            lines.clear();
            lines.extend(near[i].iter().map(|&j| {
                let away = avoidance::away_if_coincident(i, j);
                orca::neighbour_line(me, &b[j], 2.0 * RADIUS, 0.5, HORIZON, DT, away)
            }));
            let wanted = me.velocity * (V_MAX / 0.4);
            sum += lp::solve(&lines, 0, V_MAX, wanted, &mut scratch);
        }
        sum
    });
}

#[divan::bench(args = SIZES)]
fn solve_dodgy(bencher: Bencher, n: usize) {
    let b = bodies(&crowd(n));
    let near = neighbours(&mut NeighbourGrid::default(), &b);
    let agents: Vec<dodgy_2d::Agent> = b
        .iter()
        .map(|b| dodgy_2d::Agent {
            position: dodgy_2d::Vec2::new(b.position.x as f32, b.position.y as f32),
            velocity: dodgy_2d::Vec2::new(b.velocity.x as f32, b.velocity.y as f32),
            radius: RADIUS as f32,
            avoidance_responsibility: 1.0,
        })
        .collect();
    let options = dodgy_2d::AvoidanceOptions {
        obstacle_margin: 0.0,
        time_horizon: HORIZON as f32,
        obstacle_time_horizon: 1.0,
    };
    let mut list: Vec<Cow<dodgy_2d::Agent>> = Vec::new();
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        let mut sum = dodgy_2d::Vec2::ZERO;
        for (i, me) in agents.iter().enumerate() {
            list.clear();
            list.extend(near[i].iter().map(|&j| Cow::Borrowed(&agents[j])));
            let wanted = me.velocity * (V_MAX as f32 / 0.4);
            sum +=
                me.compute_avoiding_velocity(&list, &[], wanted, V_MAX as f32, DT as f32, &options);
        }
        sum
    });
}
