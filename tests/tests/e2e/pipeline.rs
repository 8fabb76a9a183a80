//! Pipelined lockstep (`[timing] pipeline = true`): physics k → k+1 runs with the commands of
//! tick k−1 while the controller computes tick k. Through the real binaries: byte-identical
//! run to run and across an identical-settings swap, what realtime does when every deadline
//! is met, and a controller's crash or hang handled as in the other modes.

use std::path::PathBuf;
use std::time::Duration;

use fleet_tests::*;

const PIPELINE: [&str; 2] = ["--set", "timing.pipeline=true"];

/// `fleet run scenario --out out args…`, which must succeed and leave nothing behind; its
/// summary.
fn run(scenario: &std::path::Path, out: &std::path::Path, args: &[&str]) -> serde_json::Value {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(args);
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    read_json(&out.join("summary.json"))
}

fn trajectories(out: &std::path::Path) -> Vec<u8> {
    std::fs::read(out.join("trajectories.csv")).unwrap()
}

#[test]
fn two_pipelined_runs_are_byte_identical_and_not_the_serial_run() {
    let dir = scratch("pipeline-determinism");
    let scenario = config("tests/park-small.toml");
    let a = run(&scenario, &dir.join("a"), &PIPELINE);
    run(&scenario, &dir.join("b"), &PIPELINE);
    let serial = run(&scenario, &dir.join("serial"), &[]);
    assert_eq!(a["mode"], "lockstep", "{a:#}");
    assert_eq!(a["pipeline"], true, "{a:#}");
    assert_eq!(serial["pipeline"], false, "{serial:#}");
    assert_eq!(a["watchdog_stops"], 0, "{a:#}");
    assert_eq!(a["all_done"], true, "{a:#}");
    assert_eq!(serial["all_done"], true, "{serial:#}");
    let (ta, tb) = (trajectories(&dir.join("a")), trajectories(&dir.join("b")));
    assert!(!ta.is_empty());
    assert!(ta == tb, "two pipelined runs of one scenario differ");
    assert!(
        ta != trajectories(&dir.join("serial")),
        "the pipelined run drove like the serial one: the commands were not a tick late"
    );
}

#[test]
fn an_identical_settings_swap_leaves_a_pipelined_run_byte_identical() {
    let dir = scratch("pipeline-swap");
    let plain = run(&config("obstacles.toml"), &dir.join("plain"), &PIPELINE);
    let swapped = run(
        &config("tests/swap-identical.toml"),
        &dir.join("swapped"),
        &PIPELINE,
    );
    let swaps = swapped["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{swapped:#}");
    assert_eq!(swaps[0]["at_tick"], 500, "{swapped:#}");
    assert_eq!(swaps[0]["missed_ticks"], 0, "{swapped:#}");
    assert_eq!(swapped["watchdog_stops"], 0, "{swapped:#}");
    assert_eq!(plain["swaps"].as_array().unwrap().len(), 0);
    assert!(
        trajectories(&dir.join("plain")) == trajectories(&dir.join("swapped")),
        "the swap changed a pipelined run's trajectories"
    );
}

/// Realtime applies the commands of tick k−1 to physics k → k+1 when they come in time, and
/// tick 0's own to physics 0 → 1: a realtime run that met every deadline drove exactly as the
/// pipelined one. The realtime run is made easy to keep on time (four robots, 10 control ticks
/// a second of 20 physics steps each, a generous command-timeout): a run that missed a deadline
/// is tried again, and the test fails if none of 3 met every deadline, since then nothing was
/// compared.
#[test]
fn a_pipelined_run_drives_as_realtime_does_when_every_deadline_is_met() {
    let dir = scratch("pipeline-realtime");
    let text = std::fs::read_to_string(config("tests/park-small.toml"))
        .unwrap()
        .replace("duration = 30.0", "duration = 3.0");
    let scenario = write_scenario(&dir, "short.toml", &text);
    let easy = [
        "--set",
        "timing.control-hz=10",
        "--set",
        "timing.physics-hz=200",
        "--set",
        "timing.command-timeout=0.5",
    ];
    let pipelined_args: Vec<&str> = easy.iter().chain(&PIPELINE).copied().collect();
    run(&scenario, &dir.join("pipelined"), &pipelined_args);
    let pipelined = trajectories(&dir.join("pipelined"));
    let realtime_args: Vec<&str> = easy
        .iter()
        .chain(&["--mode", "realtime"])
        .copied()
        .collect();
    let mut late = Vec::new();
    for attempt in 0..3 {
        let out = dir.join(format!("realtime-{attempt}"));
        let s = run(&scenario, &out, &realtime_args);
        let on_time = s["deadline_misses"] == 0 && s["sim_overruns"] == 0;
        if !on_time {
            late.push(s);
            continue;
        }
        assert_eq!(s["watchdog_stops"], 0, "{s:#}");
        assert!(
            trajectories(&out) == pipelined,
            "a realtime run that met every deadline drove otherwise than the pipelined one"
        );
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    panic!("none of 3 realtime runs met every deadline, nothing was compared: {late:#?}");
}

/// A pipelined run of the small park scenario by the fixture controller misbehaving as
/// `fixture` says, to a successful end: its summary.json and results folder.
fn pipelined_fixture_run(
    name: &str,
    fixture: &str,
    extra: &[&str],
) -> (serde_json::Value, PathBuf) {
    let out = scratch(name).join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out)
        .args(PIPELINE)
        .args(extra)
        .arg("--controller-bin")
        .arg(bin("fixture-controller"))
        .env("FLEET_FIXTURE", fixture);
    run_to_success(cmd, name, Duration::from_secs(120));
    (read_json(&out.join("summary.json")), out)
}

#[test]
fn a_controller_that_crashes_in_a_pipelined_run_is_restarted_and_the_robots_finish() {
    let (s, _) = pipelined_fixture_run("pipeline-restart", "crash-after:40", &[]);
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "the restart is a switch to epoch 2: {s:#}");
    assert_eq!(swaps[0]["to_epoch"], 2);
}

/// A controller that stops answering but stays alive: the pipelined sim's wait for the
/// commands of tick k−1 ends at `lockstep-timeout`, the watchdog stops every robot, the
/// manager replaces the controller, and the robots finish.
#[test]
fn a_hung_controller_in_a_pipelined_run_trips_the_watchdog_and_is_replaced() {
    let (s, out) = pipelined_fixture_run(
        "pipeline-hang",
        "hang-after:40",
        &["--set", "timing.lockstep-timeout=1"],
    );
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert!(
        s["watchdog_stops"].as_u64().unwrap() >= 4,
        "the watchdog stopped every robot: {s:#}"
    );
    assert_eq!(s["all_done"], true, "{s:#}");
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(events.contains("stopped answering"), "{events}");
}

#[test]
fn pipeline_in_realtime_is_bad_input() {
    let dir = scratch("pipeline-realtime-refused");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(dir.join("run"))
        .args(["--mode", "realtime"])
        .args(PIPELINE);
    let output = run_with_watchdog(cmd, Duration::from_secs(60));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 2, "{stderr}");
    assert!(stderr.contains("timing.pipeline"), "{stderr}");
    assert!(
        !dir.join("run").join("summary.json").exists(),
        "nothing ran"
    );
}
