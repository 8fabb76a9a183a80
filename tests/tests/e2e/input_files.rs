//! What was validated is what runs: the files a user gives are read once, bounded and without
//! blocking (a FIFO, `/dev/zero`, a `<(…)` pipe are refused by kind), a run's processes work
//! from the frozen copy in its results folder (an edit of the user's file mid-run changes
//! nothing), `fleet swap` sends what fits or is refused, limits are refused up front, and
//! `fleet run` with no scenario runs the demo from anywhere.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use fleet_tests::*;

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid C string and a mode.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

fn fleet_in(dir: &Path) -> Command {
    let mut cmd = Command::new(bin("fleet"));
    cmd.current_dir(dir).stdin(std::process::Stdio::null());
    cmd
}

/// `fleet ARGS…` under a watchdog (a blocked read would hang here forever).
fn refused(args: &[&str], what: &str) -> String {
    let dir = scratch("refused");
    let mut cmd = fleet_in(&dir);
    cmd.args(args);
    let out = run_with_watchdog(cmd, Duration::from_secs(20));
    let err = text(&out.stderr);
    assert_eq!(code(out.status), 2, "{args:?}: {err}");
    assert!(err.contains(what), "{args:?}: expected {what:?} in: {err}");
    err
}

#[test]
fn a_fifo_or_a_device_as_the_scenario_is_refused_at_once() {
    let dir = scratch("fifo-scenario");
    let fifo = dir.join("scenario.toml");
    mkfifo(&fifo);
    let fifo = fifo.to_str().unwrap();
    for cmd in ["run", "check", "stress"] {
        let err = refused(&[cmd, fifo], "is a pipe (FIFO), not a regular file");
        assert!(err.contains(fifo), "{err}");
        refused(&[cmd, "/dev/zero"], "/dev/zero is a character device");
    }
    // The sim and the controller started by hand read their --scenario the same way.
    for name in ["fleet-sim", "fleet-controller"] {
        let mut cmd = Command::new(bin(name));
        cmd.args(["--scenario", "/dev/zero", "--domain", "devzero-test"]);
        let out = run_with_watchdog(cmd, Duration::from_secs(20));
        assert_eq!(code(out.status), 2, "{name}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains("character device"), "{name}");
    }
}

#[test]
fn a_process_substitution_is_refused_as_a_pipe() {
    // `fleet run <(cat s.toml)`: the shell passes /dev/fd/N, a pipe that reads once.
    let script = format!(
        "exec {} run <(cat {})",
        bin("fleet").display(),
        config("tests/park-small.toml").display()
    );
    let mut cmd = Command::new("bash");
    cmd.args(["-c", &script]);
    let out = run_with_watchdog(cmd, Duration::from_secs(20));
    let err = text(&out.stderr);
    assert_eq!(code(out.status), 2, "{err}");
    assert!(
        err.contains("/dev/fd/") && err.contains("a pipe (FIFO)"),
        "{err}"
    );
}

#[test]
fn a_scenario_over_the_size_limit_is_refused_naming_it() {
    let dir = scratch("big-scenario");
    let mut big = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    big.push_str(&format!("# {}\n", "x".repeat(4 << 20)));
    let path = write_scenario(&dir, "big.toml", &big);
    refused(
        &["check", path.to_str().unwrap()],
        "larger than the 4 MiB limit",
    );
}

#[test]
fn ten_million_robots_are_refused_before_anything_is_generated() {
    // Before the limit this spent minutes and gigabytes and then named the wrong problem; the
    // watchdog (a few seconds) is the test.
    let demo = config("demo.toml");
    let demo = demo.to_str().unwrap();
    let err = refused(&["run", demo, "--robots", "10000000"], "--robots");
    assert!(
        err.contains("10,000,000") && err.contains("limit of 100,000 robots"),
        "{err}"
    );
    refused(
        &["check", demo, "--robots", "10000000"],
        "limit of 100,000 robots",
    );
    let stress = config("stress.toml");
    let stress = stress.to_str().unwrap();
    refused(
        &["stress", stress, "--robots", "1000,10000000"],
        "--robots 10000000: over the limit of 100,000",
    );
    let dir = scratch("huge-fleet");
    let text = std::fs::read_to_string(config("demo.toml"))
        .unwrap()
        .replace("count = 35", "count = 10000000");
    let path = write_scenario(&dir, "huge.toml", &text);
    refused(
        &["run", path.to_str().unwrap()],
        "`fleet.count`: a fleet of 10,000,001 robots",
    );
    // An arena the generator would enumerate forever.
    let huge_arena =
        "[scenario]\nduration = 5.0\n[world]\nsize = [1e9, 1e9]\n[fleet]\ncount = 10\n";
    let path = write_scenario(&dir, "arena.toml", huge_arena);
    let err = refused(
        &["check", path.to_str().unwrap()],
        "grid cells, over the generator's limit",
    );
    assert!(err.contains("4,000,000 cells"), "{err}");
}

#[test]
fn fleet_run_without_a_scenario_runs_the_demo_from_anywhere() {
    // An empty working directory: the demo built into the binary.
    let dir = scratch("builtin-demo");
    let out = dir.join("out");
    let mut cmd = fleet_in(&dir);
    cmd.args(["run", "--set", "scenario.duration=2", "--no-plot", "--out"])
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}\n{stdout}", text(&output.stderr));
    assert!(stdout.contains("running the built-in demo"), "{stdout}");
    assert_nothing_left(&run_id(&stdout));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(
        (s["scenario"].as_str(), s["robots"].as_u64()),
        (Some("demo"), Some(36)),
        "{s:#}"
    );
    let frozen = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(frozen.contains("the demo built into fleet"), "{frozen}");

    // With ./configs/demo.toml there (a checkout), that file.
    std::fs::create_dir_all(dir.join("configs")).unwrap();
    let park = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    std::fs::write(dir.join("configs/demo.toml"), park).unwrap();
    let out = dir.join("out2");
    let mut cmd = fleet_in(&dir);
    cmd.args(["run", "--set", "scenario.duration=2", "--no-plot", "--out"])
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert!(stdout.contains("running configs/demo.toml"), "{stdout}");
    assert_nothing_left(&run_id(&stdout));
    assert_eq!(read_json(&out.join("summary.json"))["robots"], 4);
}

#[test]
fn the_frozen_copy_in_the_results_folder_reruns_the_run_exactly() {
    let dir = scratch("frozen-rerun");
    let first = dir.join("first");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("demo.toml"))
        .args([
            "--robots",
            "12",
            "--set",
            "scenario.duration=6",
            "--set",
            "controller.parking.k1=0.7",
        ])
        .args(["--no-plot", "--out"])
        .arg(&first);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    // The sim and the controller were given the frozen copy, with nothing laid over it.
    let log = std::fs::read_to_string(first.join("events.jsonl")).unwrap();
    assert!(log.contains("controller-started"), "{log}");
    let again = dir.join("again");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(first.join("scenario.toml"))
        .args(["--no-plot", "--out"])
        .arg(&again);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    let a = std::fs::read(first.join("trajectories.csv")).unwrap();
    let b = std::fs::read(again.join("trajectories.csv")).unwrap();
    assert!(a == b, "the frozen copy ran differently");
    assert_eq!(read_json(&again.join("summary.json"))["robots"], 12);
}

/// The goals of `scenario`'s robots, in id order.
fn goals(summary: &serde_json::Value) -> Vec<[f64; 2]> {
    summary["per_robot"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            [
                r["goal"][0].as_f64().unwrap(),
                r["goal"][1].as_f64().unwrap(),
            ]
        })
        .collect()
}

#[test]
fn an_edit_of_the_scenario_mid_run_does_not_reach_the_restarted_controller() {
    let dir = scratch("edit-restart");
    let original = std::fs::read_to_string(config("tests/restart-realtime.toml")).unwrap();
    let scenario = write_scenario(&dir, "s.toml", &original);
    let out = dir.join("run");
    let (child, domain) = start_run(&scenario, &out, &[]);
    // Move every goal 3 m over, then kill the controller: its replacement must not see it.
    let edited = original
        .replace("park = [0.5, -2.0, 0.0]", "park = [-2.0, -3.0, 0.0]")
        .replace("park = [0.5, 0.0, 0.0]", "park = [3.5, 0.0, 0.0]")
        .replace("park = [0.5, 2.5, 0.5]", "park = [3.5, 3.0, 0.5]");
    assert_ne!(edited, original);
    std::fs::write(&scenario, edited).unwrap();
    let controller = child_pid(&domain, "fleet-controller");
    unsafe { libc::kill(controller as i32, libc::SIGKILL) };
    let output = wait_with_watchdog(child, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    assert_eq!(goals(&s), [[0.5, -2.0], [0.5, 0.0], [0.5, 2.5]], "{s:#}");
    for r in s["per_robot"].as_array().unwrap() {
        let (f, g) = (&r["final"], &r["goal"]);
        let d = (f[0].as_f64().unwrap() - g[0].as_f64().unwrap())
            .hypot(f[1].as_f64().unwrap() - g[1].as_f64().unwrap());
        assert!(
            d < 0.1,
            "robot {} ended {d} m from its original goal: {s:#}",
            r["id"]
        );
    }
}

#[test]
fn an_edit_of_the_frozen_copy_mid_run_is_refused_by_the_restarted_controller() {
    let dir = scratch("edit-frozen");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/restart-realtime.toml"), &out, &[]);
    let frozen = out.join("scenario.toml");
    let mode =
        std::os::unix::fs::PermissionsExt::mode(&std::fs::metadata(&frozen).unwrap().permissions());
    assert_eq!(
        mode & 0o222,
        0,
        "the frozen copy is written read-only: {mode:o}"
    );
    // Someone edits the run's own copy (root ignores the mode), then the controller dies: its
    // replacement must refuse the edited copy, and the run must fail, not park elsewhere.
    let original = std::fs::read_to_string(&frozen).unwrap();
    let edited = original.replace("park = [0.5, 0.0, 0.0]", "park = [3.5, 0.0, 0.0]");
    assert_ne!(edited, original);
    std::fs::write(&frozen, edited).unwrap();
    let controller = child_pid(&domain, "fleet-controller");
    unsafe { libc::kill(controller as i32, libc::SIGKILL) };
    let output = wait_with_watchdog(child, Duration::from_secs(120));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(
        stderr.contains("changed after the run started"),
        "names the edited copy: {stderr}"
    );
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_ne!(s["all_done"], true, "{s:#}");
}

fn swap(run: &str, args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(bin("fleet"));
    cmd.arg("swap").arg(run).args(args);
    run_with_watchdog(cmd, Duration::from_secs(90))
}

#[test]
fn a_swap_from_a_fifo_or_a_device_or_over_the_text_limit_is_refused_and_the_run_goes_on() {
    let dir = scratch("swap-files");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    let fifo: PathBuf = dir.join("settings.toml");
    mkfifo(&fifo);
    // Before: the manager opened the FIFO inside its supervision loop and froze there.
    let o = swap(&domain, &["--scenario", fifo.to_str().unwrap()]);
    assert_eq!(code(o.status), 2, "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("a pipe (FIFO)"),
        "{}",
        text(&o.stderr)
    );
    let o = swap(&domain, &["--scenario", "/dev/zero"]);
    assert_eq!(code(o.status), 2, "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("character device"),
        "{}",
        text(&o.stderr)
    );
    // A --set that does not fit the request is refused, not cut to a different value.
    let long = format!("controller.parking.k1=0.{}", "1".repeat(2100));
    let o = swap(&domain, &["--set", &long]);
    assert_eq!(code(o.status), 2, "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("2048-byte limit"),
        "{}",
        text(&o.stderr)
    );
    // Settings the run refuses (a negative gain, a gain that is not a number) are bad input
    // too: exit 2 naming the key, nothing started.
    for bad in ["controller.parking.k1=-1", "controller.parking.k1=abc"] {
        let o = swap(&domain, &["--set", bad]);
        let stderr = text(&o.stderr);
        assert_eq!(code(o.status), 2, "{bad}: {stderr}");
        assert!(
            stderr.contains("refused the swap") && stderr.contains("k1"),
            "{bad}: {stderr}"
        );
    }
    assert!(
        !out.join("scenario-e2.toml").exists(),
        "nothing was started for a refused swap"
    );
    // The run is unharmed: a good swap, from a settings file, goes through.
    let settings = write_scenario(&dir, "gains.toml", "[controller.parking]\nk1 = 0.6\n");
    let o = swap(&domain, &["--scenario", settings.to_str().unwrap()]);
    assert_eq!(code(o.status), 0, "{}", text(&o.stderr));
    let frozen = std::fs::read_to_string(out.join("scenario-e2.toml")).unwrap();
    assert!(frozen.contains("k1 = 0.6"), "{frozen}");
    // SIGTERM ends it cleanly, with nothing left.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["swaps"].as_array().unwrap().len(), 1, "{s:#}");
}
