//! Interrupting `fleet` or killing one of its processes: the right exit code, results so far
//! written, nothing left behind.

use std::time::Duration;

use fleet_tests::*;

#[test]
fn sigterm_to_fleet_stops_both_children_and_keeps_the_results() {
    let dir = scratch("sigterm");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["ended_by"], "interrupted");
    assert!(summary["ticks"].as_u64().unwrap() > 0);
}

#[test]
fn sigint_to_fleet_exits_130() {
    let dir = scratch("sigint");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-lockstep.toml"), &out, &[]);
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 130, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    assert_eq!(
        read_json(&out.join("summary.json"))["ended_by"],
        "interrupted"
    );
}

#[test]
fn a_killed_sim_fails_the_run_naming_it_and_leaves_nothing() {
    let dir = scratch("kill-sim");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-lockstep.toml"), &out, &[]);
    let sim = child_pid(&domain, "fleet-sim");
    unsafe { libc::kill(sim as i32, libc::SIGKILL) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(
        stderr.contains("fleet-sim was killed by signal 9"),
        "{stderr}"
    );
    assert_nothing_left(&domain);
}

#[test]
fn a_killed_controller_fails_the_run_naming_it_and_leaves_nothing() {
    let dir = scratch("kill-controller");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/never-restart.toml"), &out, &[]);
    let controller = child_pid(&domain, "fleet-controller");
    unsafe { libc::kill(controller as i32, libc::SIGKILL) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(
        stderr.contains("fleet-controller was killed by signal 9"),
        "{stderr}"
    );
    assert_nothing_left(&domain);
    // The sim was stopped in order and wrote what it had; a failure, not a Ctrl-C.
    assert_eq!(
        read_json(&out.join("summary.json"))["ended_by"],
        "controller-failed"
    );
}

#[test]
fn a_fleet_killed_with_sigkill_is_cleaned_up_by_the_next_run() {
    let dir = scratch("kill-fleet");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-lockstep.toml"), &out, &[]);
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    let _ = wait_with_watchdog(child, Duration::from_secs(10));
    // The children notice their manager is gone and exit.
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while !processes_of(&domain).is_empty() {
        assert!(
            std::time::Instant::now() < deadline,
            "children outlived their manager"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // The next run cleans what the dead one left.
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(dir.join("next"));
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
}
