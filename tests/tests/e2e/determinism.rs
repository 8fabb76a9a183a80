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
