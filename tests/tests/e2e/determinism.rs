//! Lockstep runs with the same seed are byte-identical.

use std::time::Duration;

use fleet_tests::*;

fn run_once(
    dir: &std::path::Path,
    name: &str,
    scenario: &std::path::Path,
    robots: Option<usize>,
) -> Vec<u8> {
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run").arg(scenario).arg("--out").arg(&out);
    if let Some(n) = robots {
        cmd.args(["--robots", &n.to_string()]);
    }
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    std::fs::read(out.join("trajectories.csv")).unwrap()
}

#[test]
fn two_lockstep_runs_give_identical_trajectories() {
    let dir = scratch("determinism");
    let a = run_once(&dir, "a", &config("tests/park-small.toml"), None);
    let b = run_once(&dir, "b", &config("tests/park-small.toml"), None);
    assert!(!a.is_empty());
    assert!(
        a == b,
        "trajectories.csv differs between two runs of one scenario"
    );
}

#[test]
fn a_generated_fleet_is_identical_too_and_the_seed_matters() {
    let dir = scratch("determinism-fleet");
    let text = std::fs::read_to_string(config("demo.toml"))
        .unwrap()
        .replace("duration = 40.0", "duration = 4.0");
    let s7 = write_scenario(&dir, "s7.toml", &text);
    let s8 = write_scenario(&dir, "s8.toml", &text.replace("seed = 7", "seed = 8"));
    let a = run_once(&dir, "a", &s7, Some(12));
    let b = run_once(&dir, "b", &s7, Some(12));
    let c = run_once(&dir, "c", &s8, Some(12));
    assert!(a == b, "same seed, different trajectories");
    assert!(a != c, "another seed should give another fleet");
}

/// What the sim logs when asked for worker threads a build without `parallel` has not got.
const NO_WORKERS: &str = "ignored: this build has no physics worker threads";

/// A jam on two physics worker threads (rapier's parallel solver) is byte-identical run to run,
/// and to the same run on one worker (rapier lays its parallel solve out by the scene, not by
/// the pool's size, so `physics-threads = 0`, whose count depends on the machine's CPUs, gives
/// every machine the same run): 1,000 robots of crossing-10k sent across each other collide
/// within seconds. The default build has no worker threads (`parallel` is opt-in: `cargo build
/// --release --features fleet-manager/parallel`): there the sim must say in its log that it
/// ignores `physics-threads = 2`, and the runs are still compared run to run; built with the
/// feature, it must not say so, and one worker is compared against two.
#[test]
fn a_jam_is_identical_run_to_run_and_on_one_or_two_physics_workers() {
    let dir = scratch("determinism-workers");
    let run = |name: &str, workers: u32| -> (Vec<u8>, serde_json::Value, String) {
        let out = dir.join(name);
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(config("crossing-10k.toml"))
            .args(["--robots", "1000", "--mode", "lockstep", "--no-plot"])
            .args(["--set", "scenario.duration=8"])
            .args(["--set", &format!("timing.physics-threads={workers}")])
            .arg("--out")
            .arg(&out);
        let output = run_with_watchdog(cmd, Duration::from_secs(300));
        let stdout = text(&output.stdout);
        assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
        assert_nothing_left(&run_id(&stdout));
        (
            std::fs::read(out.join("trajectories.csv")).unwrap(),
            read_json(&out.join("summary.json")),
            std::fs::read_to_string(out.join("sim.log")).unwrap(),
        )
    };
    let (a, summary, log_a) = run("a", 2);
    let (b, _, log_b) = run("b", 2);
    let (c, _, log_c) = run("c", 1);
    let parallel = !log_a.contains(NO_WORKERS);
    eprintln!("the fleet binary has physics worker threads: {parallel}");
    assert_eq!(log_b.contains(NO_WORKERS), !parallel, "{log_b}");
    assert!(
        !log_c.contains(NO_WORKERS),
        "one worker is no request for threads: {log_c}"
    );
    assert!(
        summary["collisions"].as_u64().unwrap() > 0,
        "robots in contact: {summary:#}"
    );
    assert!(!a.is_empty());
    assert!(
        a == b,
        "trajectories.csv differs between two runs on two workers"
    );
    assert!(
        a == c,
        "trajectories.csv differs between two workers and one"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[[events]]` written per group, out of time order (group baseline's swap at 9 s first, then
/// brisk's at 6 s): the scenario's swaps are taken in time order, so the lockstep sim holds at
/// 6 s for brisk's swap as at 9 s for baseline's. Each switch lands on its scripted tick, and
/// two runs are byte-identical (taken in file order, brisk's Activate landed at whatever tick
/// its controller was ready, a wall-clock matter).
#[test]
fn two_groups_events_out_of_time_order_are_identical_run_to_run() {
    let dir = scratch("determinism-events-order");
    let events = "\n[[events]]\nat = 9.0\n\
                  swap-controller = { group = \"baseline\", set = { \"controller.parking.k1\" = 0.7 } }\n\
                  \n[[events]]\nat = 6.0\n\
                  swap-controller = { group = \"brisk\", set = { \"controller.parking.k1\" = 0.4 } }\n";
    let text = std::fs::read_to_string(config("groups.toml")).unwrap() + events;
    let scenario = write_scenario(&dir, "reversed.toml", &text);
    let run = |name: &str| -> (Vec<u8>, serde_json::Value) {
        let out = dir.join(name);
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(&scenario)
            .args(["--mode", "lockstep", "--no-plot"])
            .args(["--set", "scenario.duration=12"])
            .arg("--out")
            .arg(&out);
        run_to_success(cmd, name, Duration::from_secs(180));
        (
            std::fs::read(out.join("trajectories.csv")).unwrap(),
            read_json(&out.join("summary.json")),
        )
    };
    let (a, summary) = run("a");
    let (b, _) = run("b");
    let swaps = summary["swaps"].as_array().unwrap();
    let at = |group: &str| {
        swaps
            .iter()
            .find(|s| s["group"] == group)
            .unwrap_or_else(|| panic!("no swap of {group}: {summary:#}"))["at_tick"]
            .as_u64()
            .unwrap()
    };
    // 50 Hz control (the default): 6 s is tick 300, 9 s tick 450.
    assert_eq!(
        (at("brisk"), at("baseline")),
        (300, 450),
        "each group switched at its scripted time: {summary:#}"
    );
    assert!(!a.is_empty());
    assert!(
        a == b,
        "trajectories.csv differs between two runs with events out of time order"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
