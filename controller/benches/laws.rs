//! What one control tick of each law costs per robot, for fleets of 1000 and 10000 robots.
//!
//! Each tick benchmark runs one tick of a whole fleet (the reported time) and counts it as N
//! items, so the throughput column is robots per second; time per robot = time / N. The robots
//! drive on the ideal unicycle under their own commands, so every tick sees new poses (and the
//! task runners go through their real phases); every [`WINDOW`] ticks the fleet starts over.
//! `unicycle_step_only` times that harness alone (moving the robots, no law): subtract it.
//!
//! - `parking_law`: [`parking_command`] on varied poses and goals, some on their goal position
//!   facing the wrong way;
//! - `park_task`, `flatness_task`, `pure_pursuit_task`: [`RobotTask::update`] for park,
//!   `trajectory` and `path = { tracker = "pure-pursuit" }` tasks;
//! - `build_trajectory_tasks`: [`build_tasks`] for trajectory tasks (cubic reference, time
//!   scaling, clearance check): the one-off start-up cost.
//!
//! Run: `cargo bench -p fleet-controller --bench laws` (a name filter may follow, e.g. `-- flatness`).

use std::f64::consts::PI;
use std::hint::black_box;

use divan::counter::ItemsCount;
use divan::Bencher;
use fleet_controller::laws::parking::parking_command;
use fleet_controller::laws::unicycle::step;
use fleet_controller::laws::Command;
use fleet_controller::task::{build_tasks, RobotTask};
use fleet_protocol::reference::Limits;
use fleet_protocol::scenario::{self, Overrides, Pose, ResolvedScenario};
use fleet_protocol::wire::RobotState;

fn main() {
    divan::main();
}

const SIZES: [usize; 2] = [1000, 10000];
/// Ticks before the fleet starts over (5 s at 50 Hz): short of every task's end.
const WINDOW: u64 = 250;
/// Distance between neighbouring starts (m): tasks stay within their own cell.
const SPACING: f64 = 8.0;

/// A scenario of `n` robots on a square grid, robot i with heading φ_i (the golden angle times
/// i) and the task `task(i, local)` gives, where `local(dx, dy)` is a point in its start frame.
fn scenario(
    n: usize,
    task: impl Fn(usize, &dyn Fn(f64, f64) -> [f64; 2]) -> String,
) -> ResolvedScenario {
    let cols = (n as f64).sqrt().ceil() as usize;
    let size = cols as f64 * SPACING + 2.0;
    let mut text = format!("[scenario]\nduration = 60.0\n[world]\nsize = [{size:.1}, {size:.1}]\n");
    for i in 0..n {
        let x = ((i % cols) as f64 + 0.5) * SPACING - 0.5 * cols as f64 * SPACING;
        let y = ((i / cols) as f64 + 0.5) * SPACING - 0.5 * cols as f64 * SPACING;
        let phi = heading(i);
        let local = |dx: f64, dy: f64| {
            [
                x + dx * phi.cos() - dy * phi.sin(),
                y + dx * phi.sin() + dy * phi.cos(),
            ]
        };
        text += &format!(
            "[[robots]]\nstart = [{x:.4}, {y:.4}, {phi:.4}]\n{}\n",
            task(i, &local)
        );
    }
    scenario::parse(&text, "bench", "bench", &Overrides::default())
        .expect("the bench scenario is valid")
}

fn heading(i: usize) -> f64 {
    (i as f64 * 2.399_963).rem_euclid(2.0 * PI) - PI
}

fn pose(p: [f64; 2], theta: f64) -> String {
    format!("[{:.4}, {:.4}, {theta:.4}]", p[0], p[1])
}

/// Goals 0.5 to 3.5 m ahead, to either side, at varied headings; every 11th robot starts on its
/// goal position, facing the wrong way.
fn park_scenario(n: usize) -> ResolvedScenario {
    scenario(n, |i, local| {
        let ahead = if i % 11 == 0 {
            0.0
        } else {
            0.5 + (i % 7) as f64 * 0.5
        };
        let goal = local(ahead, (i % 5) as f64 * 0.4 - 0.8);
        format!(
            "park = {}",
            pose(goal, heading(i) + (i % 9) as f64 * 0.5 - 2.0)
        )
    })
}

fn trajectory_scenario(n: usize) -> ResolvedScenario {
    scenario(n, |i, local| {
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let goal = pose(local(3.0, side), heading(i) + 0.5 * side);
        format!("trajectory = {{ goal = {goal}, duration = 12.0 }}")
    })
}

fn pursuit_scenario(n: usize) -> ResolvedScenario {
    scenario(n, |_, local| {
        let w = [local(1.0, 0.4), local(2.0, -0.4), local(3.0, 0.2)]
            .map(|p| format!("[{:.4}, {:.4}]", p[0], p[1]));
        format!(
            "path = {{ waypoints = [{}], tracker = \"pure-pursuit\" }}",
            w.join(", ")
        )
    })
}

/// The robots on the ideal unicycle, each moved every tick by the command its law gives.
struct Fleet {
    first: Vec<RobotState>,
    states: Vec<RobotState>,
    tick: u64,
    dt: f64,
}

impl Fleet {
    /// Starts a few cm and a few degrees off the scenario's, so that trackers see an error.
    fn new(s: &ResolvedScenario) -> Self {
        let first: Vec<RobotState> = s
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let off = ((i % 5) as f64 - 2.0) * 0.02;
                RobotState {
                    x: r.start.x + off,
                    y: r.start.y - off,
                    theta: r.start.theta + off,
                    ..Default::default()
                }
            })
            .collect();
        Self {
            states: first.clone(),
            first,
            tick: 0,
            dt: s.timing.control_dt(),
        }
    }

    /// True (and back at the starts) when the window is over: the caller resets its laws.
    fn wrap(&mut self) -> bool {
        if self.tick < WINDOW {
            return false;
        }
        self.states.copy_from_slice(&self.first);
        self.tick = 0;
        true
    }

    /// One control tick of the whole fleet: `law(robot, state, tick)`, then the move.
    fn tick(&mut self, mut law: impl FnMut(usize, &RobotState, u64) -> Command) {
        let tick = black_box(self.tick);
        for (i, s) in self.states.iter_mut().enumerate() {
            let cmd = black_box(law(i, black_box(&*s), tick));
            let p = step(s.pose(), cmd, self.dt);
            (s.x, s.y, s.theta, s.v, s.omega) = (p.x, p.y, p.theta, cmd.v, cmd.omega);
        }
        self.tick += 1;
    }
}

#[divan::bench(args = SIZES)]
fn unicycle_step_only(bencher: Bencher, n: usize) {
    let mut fleet = Fleet::new(&park_scenario(n));
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        fleet.wrap();
        fleet.tick(|i, _, _| Command::new(0.3, if i % 2 == 0 { 0.5 } else { -0.5 }));
    });
}

#[divan::bench(args = SIZES)]
fn parking_law(bencher: Bencher, n: usize) {
    let s = park_scenario(n);
    let gains = s.parking;
    let goals: Vec<Pose> = s.robots.iter().map(|r| r.task.final_goal()).collect();
    let limits: Vec<Limits> = s.robots.iter().map(|r| Limits::of(&r.params)).collect();
    let mut fleet = Fleet::new(&s);
    bencher.counter(ItemsCount::new(n)).bench_local(|| {
        fleet.wrap();
        fleet.tick(|i, s, _| parking_command(s.pose(), goals[i], &gains, &limits[i]).0);
    });
}

/// One tick of the task runners of `s`'s robots.
fn tasks(bencher: Bencher, s: ResolvedScenario) {
    let mut tasks = build_tasks(&fleet_api::Fleet::of(&s)).expect("the bench references build");
    let fresh: Vec<_> = tasks.iter().map(RobotTask::freeze).collect();
    let mut fleet = Fleet::new(&s);
    bencher
        .counter(ItemsCount::new(tasks.len()))
        .bench_local(|| {
            if fleet.wrap() {
                tasks.iter_mut().zip(&fresh).for_each(|(t, f)| t.thaw(f));
            }
            fleet.tick(|i, s, tick| {
                let c = black_box(tasks[i].update(s, tick));
                Command::new(c.v, c.omega)
            });
        });
}

#[divan::bench(args = SIZES)]
fn park_task(bencher: Bencher, n: usize) {
    tasks(bencher, park_scenario(n));
}

#[divan::bench(args = SIZES)]
fn flatness_task(bencher: Bencher, n: usize) {
    tasks(bencher, trajectory_scenario(n));
}

#[divan::bench(args = SIZES)]
fn pure_pursuit_task(bencher: Bencher, n: usize) {
    tasks(bencher, pursuit_scenario(n));
}

#[divan::bench(args = [1000], sample_count = 10)]
fn build_trajectory_tasks(bencher: Bencher, n: usize) {
    let s = fleet_api::Fleet::of(&trajectory_scenario(n));
    bencher
        .counter(ItemsCount::new(n))
        .bench_local(|| build_tasks(black_box(&s)).unwrap());
}
