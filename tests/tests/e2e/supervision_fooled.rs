//! Supervision that cannot be fooled: a controller's exit that nobody asked for (status 0
//! included) is a failure, restarted and counted; a sim that stops making progress ends the
//! run with exit 1 and the results so far; a restarted controller that never becomes ready
//! (the run's shared memory removed under it) ends the run with exit 1.

use std::path::Path;
use std::process::Child;
use std::time::Duration;

use fleet_tests::*;

/// Waits for `fleet`, checks its exit code and that nothing of the run is left; the summary
/// and the events of `out`.
fn finish(child: Child, domain: &str, out: &Path, want: i32) -> (serde_json::Value, String) {
    let output = wait_with_watchdog(child, Duration::from_secs(150));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), want, "{stderr}");
    assert_nothing_left(domain);
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    (read_json(&out.join("summary.json")), events + &stderr)
}

fn signal(pid: u32, signal: i32) {
    // SAFETY: kill takes plain integers.
    assert_eq!(unsafe { libc::kill(pid as i32, signal) }, 0, "kill {pid}");
}

#[test]
fn a_controller_sent_sigterm_in_realtime_is_restarted_and_counted() {
    let dir = scratch("sigterm-ctl-realtime");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/restart-realtime.toml"), &out, &[]);
    signal(child_pid(&domain, "fleet-controller"), libc::SIGTERM);
    let (s, events) = finish(child, &domain, &out, 0);
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    assert!(events.contains("\"controller-failed\""), "{events}");
    assert!(events.contains("SIGTERM"), "the message says why: {events}");
}

#[test]
fn a_controller_sent_sigterm_in_lockstep_is_restarted_and_the_run_goes_on() {
    let dir = scratch("sigterm-ctl-lockstep");
    let out = dir.join("run");
    let scenario = config("tests/long-lockstep.toml");
    let (child, domain) = start_run(&scenario, &out, &[]);
    wait_for_tick(&domain, 20, Duration::from_secs(60));
    signal(child_pid(&domain, "fleet-controller"), libc::SIGTERM);
    // Restarted, and the sim switched to the new controller (not a crawl at one tick per
    // lockstep-timeout under the watchdog).
    let events = out.join("events.jsonl");
    wait_until(Duration::from_secs(60), "the restart to take over", || {
        std::fs::read_to_string(&events).is_ok_and(|e| e.contains("\"swap-done\""))
    });
    let manager = child.id();
    signal(manager, libc::SIGTERM);
    let (s, events) = finish(child, &domain, &out, 143);
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert!(
        events.contains("\"controller-failed\"") && events.contains("SIGTERM"),
        "{events}"
    );
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{s:#}");
    assert_eq!(swaps[0]["to_epoch"], 2);
}

/// `fleet run SCENARIO --controller-bin fixture-controller` with `FLEET_FIXTURE=fixture`.
fn with_fixture(
    fixture: &str,
    scenario: &str,
    test: &str,
    args: &[&str],
) -> (Child, std::path::PathBuf, String) {
    let dir = scratch(test);
    let out = dir.join("run");
    let (child, domain) = start_run_with_env(
        &config(scenario),
        &out,
        &[
            &[
                "--controller-bin",
                bin("fixture-controller").to_str().unwrap(),
            ],
            args,
        ]
        .concat(),
        &[("FLEET_FIXTURE", fixture)],
    );
    (child, out, domain)
}

#[test]
fn a_controller_that_exits_0_mid_run_is_a_failure_in_both_modes() {
    for (scenario, mode) in [
        ("tests/restart-realtime.toml", "realtime"),
        ("tests/park-small.toml", "lockstep"),
    ] {
        let (child, out, domain) = with_fixture(
            "exit-after:40",
            scenario,
            &format!("exit-0-{mode}"),
            &["--mode", mode],
        );
        let (s, events) = finish(child, &domain, &out, 0);
        assert_eq!(s["controller_restarts"], 1, "{mode}: {s:#}");
        assert_eq!(s["all_done"], true, "{mode}: {s:#}");
        assert!(
            events.contains("exited with code 0") && events.contains("nobody asked it to stop"),
            "{mode}: {events}"
        );
    }
}

#[test]
fn a_stopped_sim_ends_the_run_with_exit_1_and_the_results_so_far() {
    for mode in ["realtime", "lockstep"] {
        let dir = scratch(&format!("sigstop-sim-{mode}"));
        let out = dir.join("run");
        let scenario = config(&format!("tests/long-{mode}.toml"));
        let (child, domain) = start_run(&scenario, &out, &[]);
        signal(child_pid(&domain, "fleet-sim"), libc::SIGSTOP);
        let (s, events) = finish(child, &domain, &out, 1);
        assert!(events.contains("fleet-sim is stopped"), "{mode}: {events}");
        assert_eq!(
            s["ended_by"], "sim-failed",
            "{mode}: the results so far: {s:#}"
        );
        assert!(s["ticks"].as_u64().unwrap() > 0, "{mode}: {s:#}");
    }
}

#[test]
fn a_restart_that_never_becomes_ready_ends_the_run_with_exit_1() {
    let dir = scratch("shm-removed");
    let out = dir.join("run");
    // Shorter than the startup timeout: the run used to end "completed" with the fleet
    // stopped since the restart.
    let (child, domain) = start_run(
        &config("tests/long-realtime.toml"),
        &out,
        &["--set", "scenario.duration=12"],
    );
    let removed = leftover_files(&domain);
    assert!(!removed.is_empty(), "the run has files");
    for file in &removed {
        let _ = std::fs::remove_file(file);
    }
    signal(child_pid(&domain, "fleet-controller"), libc::SIGKILL);
    let output = wait_with_watchdog(child, Duration::from_secs(120));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(stderr.contains("never became ready"), "{stderr}");
    assert_nothing_left(&domain);
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(events.contains("\"controller-restarted\""), "{events}");
}

#[test]
fn a_lockstep_wait_longer_than_the_silence_limit_is_not_taken_for_a_stuck_sim() {
    // The sim waits 12 s for a hung controller's commands (lockstep-timeout), longer than the
    // 10 s of silence that mark a stuck sim: it reports while it waits, so the manager waits
    // too, then replaces the controller the watchdog caught.
    let (child, out, domain) = with_fixture(
        "hang-after:40",
        "tests/park-small.toml",
        "long-lockstep-wait",
        &["--set", "timing.lockstep-timeout=12"],
    );
    let (s, events) = finish(child, &domain, &out, 0);
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    assert!(events.contains("stopped answering"), "{events}");
    assert!(
        !events.contains("fleet-sim"),
        "the sim was not taken for stuck: {events}"
    );
}
