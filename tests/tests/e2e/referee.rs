//! The referee is not the player: the sim judges each robot's task from the measured state,
//! the same for every controller, and that verdict (not the controller's `task_status`) ends
//! the run all-done.

use std::time::Duration;

use fleet_tests::*;

/// A controller that drives like the built-in one but never reports a task done still ends the
/// run all-done once the robots are parked (it ran to its duration, not done, before), on the
/// very trajectories of the built-in controller.
#[test]
fn a_controller_that_never_claims_done_still_ends_the_run_all_done() {
    let dir = scratch("referee-silent");
    let scenario = config("tests/park-small.toml");
    let run = |name: &str, args: &[&str]| {
        let out = dir.join(name);
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .args(args);
        run_to_success(cmd, name, Duration::from_secs(120));
        out
    };
    let silent_bin = bin("silent-controller");
    let silent = run(
        "silent",
        &["--controller-bin", silent_bin.to_str().unwrap()],
    );
    let builtin = run("builtin", &[]);

    let s = read_json(&silent.join("summary.json"));
    assert_eq!(s["ended_by"], "all-done", "{s:#}");
    assert_eq!(s["all_done"], true);
    let duration = 30.0;
    assert!(s["sim_time_s"].as_f64().unwrap() < duration, "{s:#}");
    for r in s["per_robot"].as_array().unwrap() {
        assert_eq!(r["done"], true, "{r}");
        assert!(r["done_at_s"].as_f64().unwrap() > 0.0, "{r}");
        assert!(
            r.get("claimed_done_at_s").is_none(),
            "it never claimed: {r}"
        );
        assert!(r["position_error_m"].as_f64().unwrap() <= 0.05, "{r}");
    }
    // The built-in controller claims done; the verdicts, and so the run, are the same.
    let b = read_json(&builtin.join("summary.json"));
    for (rs, rb) in s["per_robot"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["per_robot"].as_array().unwrap())
    {
        assert_eq!(rs["done_at_s"], rb["done_at_s"], "{rs}\n{rb}");
        assert!(rb["claimed_done_at_s"].as_f64().is_some(), "{rb}");
    }
    assert_eq!(s["ticks"], b["ticks"]);
    let a = std::fs::read(silent.join("trajectories.csv")).unwrap();
    let c = std::fs::read(builtin.join("trajectories.csv")).unwrap();
    assert!(
        a == c,
        "the silent controller drove otherwise than the built-in one"
    );
}
