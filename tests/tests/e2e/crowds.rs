//! The crowd scenarios through the real binaries (configs/circle.toml, crossing.toml,
//! crowd.toml): with collision avoidance every robot parks and the robots stop colliding; without
//! it they collide. Lockstep with avoidance stays byte-identical run to run. The counts come from
//! the sim's `collisions` in summary.json (contact starts between robots). And the fleet
//! generator's goal assignments the scenarios use.

use std::path::Path;
use std::time::Duration;

use fleet_tests::*;
use serde_json::Value;

const AVOIDANCE_ON: &str = "controller.avoidance.enabled=true";

struct Finished {
    summary: Value,
    trajectories: Vec<u8>,
}

/// `fleet run SCENARIO --set …` in lockstep (the scenarios' mode) to its end; exit 0, nothing left.
fn run(dir: &Path, name: &str, scenario: &Path, sets: &[&str]) -> Finished {
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(&out)
        .arg("--no-plot");
    for set in sets {
        cmd.args(["--set", set]);
    }
    run_to_success(cmd, name, Duration::from_secs(300));
    Finished {
        summary: read_json(&out.join("summary.json")),
        trajectories: std::fs::read(out.join("trajectories.csv")).unwrap(),
    }
}

fn collisions(s: &Value) -> u64 {
    s["collisions"]
        .as_u64()
        .unwrap_or_else(|| panic!("no collisions in summary.json: {s:#}"))
}

fn not_done(s: &Value) -> Vec<u64> {
    s["per_robot"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["done"] != true)
        .map(|r| r["id"].as_u64().unwrap())
        .collect()
}

#[test]
fn the_circle_parks_every_robot_without_a_collision_with_avoidance_and_collides_without() {
    let dir = scratch("crowds-circle");
    let circle = config("circle.toml");
    let on = run(&dir, "on", &circle, &[AVOIDANCE_ON]).summary;
    assert_eq!(on["robots"], 50);
    assert_eq!(
        on["ended_by"],
        "all-done",
        "not parked: {:?}",
        not_done(&on)
    );
    assert_eq!(on["all_done"], true);
    assert_eq!(collisions(&on), 0, "{on:#}");
    for r in on["per_robot"].as_array().unwrap() {
        assert_eq!(r["collisions"], 0, "{r}");
        let clearance = r["min_clearance_m"].as_f64();
        assert!(clearance.is_some_and(|c| c > 0.0), "{r}");
    }
    // Without avoidance they all meet in the centre (by 20 s) and none gets through.
    let off = run(&dir, "off", &circle, &["scenario.duration=40"]).summary;
    assert!(collisions(&off) > 0, "{off:#}");
    assert_eq!(off["all_done"], false);
}

/// Pipelined lockstep (one tick of actuation delay, as in realtime) with avoidance still parks
/// the circle without a collision, and stays byte-identical run to run.
#[test]
fn pipelined_avoidance_parks_the_circle_without_a_collision_run_to_run_alike() {
    let dir = scratch("crowds-pipelined");
    let circle = config("circle.toml");
    let sets = [AVOIDANCE_ON, "timing.pipeline=true"];
    let a = run(&dir, "a", &circle, &sets);
    let b = run(&dir, "b", &circle, &sets);
    assert_eq!(a.summary["pipeline"], true, "{:#}", a.summary);
    assert_eq!(
        a.summary["all_done"],
        true,
        "not parked: {:?}",
        not_done(&a.summary)
    );
    assert_eq!(collisions(&a.summary), 0, "{:#}", a.summary);
    assert!(
        a.trajectories == b.trajectories,
        "two pipelined runs with avoidance differ"
    );
}

/// Avoidance switched on by a live swap (a scripted `[[events]]` swap of `controller.*`
/// settings) before the robots meet: the circle then parks without a collision, and the swap
/// misses no tick.
#[test]
fn a_swap_that_turns_avoidance_on_mid_run_keeps_the_circle_apart() {
    let dir = scratch("crowds-swap-on");
    let circle = std::fs::read_to_string(config("circle.toml")).unwrap();
    let scenario = write_scenario(
        &dir,
        "circle-swap.toml",
        &format!(
            "{circle}\n[[events]]\nat = 4.0\n\
             swap-controller = {{ set = {{ \"controller.avoidance.enabled\" = true }} }}\n"
        ),
    );
    let s = run(&dir, "swap", &scenario, &[]).summary;
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{s:#}");
    assert_eq!(swaps[0]["missed_ticks"], 0, "{s:#}");
    assert_eq!(s["all_done"], true, "not parked: {:?}", not_done(&s));
    assert_eq!(collisions(&s), 0, "{s:#}");
}

#[test]
fn lockstep_with_avoidance_is_byte_identical_run_to_run() {
    let dir = scratch("crowds-determinism");
    let circle = config("circle.toml");
    let short = "scenario.duration=30";
    let a = run(&dir, "a", &circle, &[AVOIDANCE_ON, short]).trajectories;
    let b = run(&dir, "b", &circle, &[AVOIDANCE_ON, short]).trajectories;
    assert!(!a.is_empty());
    assert!(
        a == b,
        "trajectories.csv differs between two runs with avoidance"
    );
    let off = run(&dir, "off", &circle, &[short]).trajectories;
    assert!(a != off, "avoidance on drove exactly as avoidance off");
}

/// Every robot parked with avoidance, and its collisions at most 5% of avoidance off's.
fn parks_all_and_cuts_collisions(name: &str) {
    let dir = scratch(&format!("crowds-{name}"));
    let file = config(&format!("{name}.toml"));
    let on = run(&dir, "on", &file, &[AVOIDANCE_ON]).summary;
    let off = run(&dir, "off", &file, &[]).summary;
    let (with, without) = (collisions(&on), collisions(&off));
    assert_eq!(
        on["all_done"],
        true,
        "{name}: not parked {:?}",
        not_done(&on)
    );
    assert!(without > 0, "{name}: no collision without avoidance");
    assert!(
        with * 20 <= without,
        "{name}: {with} collisions with avoidance, {without} without (a cut of less than 95%)"
    );
}

#[test]
fn crossing_parks_every_robot_and_cuts_collisions_by_95_percent() {
    parks_all_and_cuts_collisions("crossing");
}

#[test]
fn crowd_parks_every_robot_and_cuts_collisions_by_95_percent() {
    parks_all_and_cuts_collisions("crowd");
}

#[test]
fn a_fleet_whose_goals_follow_its_starts_needs_no_goal_cells() {
    // goals = "offset" with a goal region that holds no cell indexed an empty list (a panic,
    // exit 101); the goals follow the starts, so the region is not used.
    let dir = scratch("crowds-goal-region");
    for goals in [
        "goals = \"offset\"\ngoal-offset = [0.0, 2.0]",
        "goals = \"swap-pairs\"",
    ] {
        let file = write_scenario(
            &dir,
            "s.toml",
            &format!(
                "[scenario]\nduration = 10.0\n[world]\nsize = [10.0, 10.0]\n[fleet]\ncount = 2\n\
                 {goals}\nstart-region = [-5.0, -5.0, 0.0, 0.0]\n\
                 goal-region = [4.9, 4.9, 5.0, 5.0]\n"
            ),
        );
        let mut cmd = fleet();
        cmd.arg("check").arg(&file);
        let output = run_with_watchdog(cmd, Duration::from_secs(30));
        assert_eq!(
            code(output.status),
            0,
            "{goals}: {}{}",
            text(&output.stdout),
            text(&output.stderr)
        );
        assert!(text(&output.stdout).contains("robots     2"), "{goals}");
    }
}
