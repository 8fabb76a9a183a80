//! Faults of the controller: killed, crashed, hung, talking nonsense, impersonated — the
//! watchdog stops the robots, the manager restarts the controller, the robots finish, and
//! nothing bad is ever applied.

use std::process::{Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

fn finish(child: std::process::Child, domain: &str) -> serde_json::Value {
    let output = wait_with_watchdog(child, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(domain);
    let out = std::path::PathBuf::from(
        text(&output.stdout)
            .lines()
            .find_map(|l| l.trim().strip_prefix("results: ").map(str::to_owned))
            .expect("results line"),
    );
    read_json(&out.join("summary.json"))
}

#[test]
fn a_killed_controller_is_restarted_and_the_robots_finish() {
    let dir = scratch("restart-kill");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/restart-realtime.toml"), &out, &[]);
    let controller = child_pid(&domain, "fleet-controller");
    unsafe { libc::kill(controller as i32, libc::SIGKILL) };
    let s = finish(child, &domain);
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert!(
        s["watchdog_stops"].as_u64().unwrap() >= 3,
        "the watchdog stopped every robot: {s:#}"
    );
    assert_eq!(s["all_done"], true, "{s:#}");
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "the restart is a switch to epoch 2");
    assert_eq!(swaps[0]["to_epoch"], 2);
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(
        events.contains("\"controller-failed\"") && events.contains("\"controller-restarted\""),
        "{events}"
    );
    assert!(events.contains("killed by signal 9"), "{events}");
}

fn with_fixture(fixture: &str, scenario: &str, test: &str) -> (serde_json::Value, String) {
    let dir = scratch(test);
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config(scenario))
        .arg("--out")
        .arg(&out)
        .arg("--controller-bin")
        .arg(bin("fixture-controller"))
        .env("FLEET_FIXTURE", fixture);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    (
        read_json(&out.join("summary.json")),
        std::fs::read_to_string(out.join("events.jsonl")).unwrap(),
    )
}

#[test]
fn a_controller_that_crashes_is_restarted_and_the_robots_finish() {
    let (s, events) = with_fixture(
        "crash-after:40",
        "tests/restart-realtime.toml",
        "restart-crash",
    );
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert_eq!(s["all_done"], true);
    assert!(events.contains("signal 6"), "aborted: {events}");
}

#[test]
fn a_controller_that_fails_before_tick_0_is_restarted_and_takes_over_in_lockstep() {
    let dir = scratch("restart-at-start");
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--controller-bin")
        .arg(bin("fixture-controller"))
        .env("FLEET_FIXTURE", "fail-at-start");
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let (stdout, stderr) = (text(&output.stdout), text(&output.stderr));
    assert_eq!(code(output.status), 0, "{stderr}");
    assert_nothing_left(&run_id(&stdout));
    let s = read_json(&out.join("summary.json"));
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    assert!(events.contains("failing at start"), "{events}");
    assert!(
        events.contains("swap-done"),
        "the restart took over: {events}"
    );
    // The person at the terminal is told, not only events.jsonl.
    assert!(
        stderr.contains("fleet: warning:") && stderr.contains("exited with code 1"),
        "{stderr}"
    );
    assert!(
        stderr.contains("restarting the controller as epoch 2"),
        "{stderr}"
    );
    assert!(stdout.contains("controller restarts 1"), "{stdout}");
}

#[test]
fn a_restarted_controller_that_fails_too_is_restarted_again_within_max_restarts() {
    let (s, events) = with_fixture("fail-at-start:2", "tests/park-small.toml", "restart-twice");
    assert_eq!(s["controller_restarts"], 2, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    assert_eq!(
        events.matches("\"controller-failed\"").count(),
        2,
        "{events}"
    );
}

#[test]
fn a_hung_controller_is_detected_killed_and_replaced() {
    let (s, events) = with_fixture(
        "hang-after:40",
        "tests/restart-realtime.toml",
        "restart-hang",
    );
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    assert!(s["watchdog_stops"].as_u64().unwrap() >= 3);
    assert_eq!(s["all_done"], true);
    assert!(events.contains("stopped answering"), "{events}");
}

#[test]
fn bad_commands_are_never_applied_as_given_and_are_counted() {
    let (s, _) = with_fixture("bad-commands", "tests/bad-commands.toml", "bad-commands");
    let ticks = s["ticks"].as_u64().unwrap();
    assert_eq!(
        s["commands_rejected"].as_u64(),
        Some(ticks),
        "robot 0's NaN every tick"
    );
    assert_eq!(
        s["commands_clamped"].as_u64(),
        Some(ticks),
        "robot 1's overspeed every tick"
    );
    let r0 = &s["per_robot"][0];
    let moved = (r0["final"][0].as_f64().unwrap() - r0["start"][0].as_f64().unwrap()).abs();
    assert!(moved < 0.01, "the NaN robot was stopped, not driven: {r0}");
    let r1 = &s["per_robot"][1];
    assert!(
        r1["final"][0].as_f64().unwrap() > r1["start"][0].as_f64().unwrap() + 1.0,
        "clamped, still applied: {r1}"
    );
}

#[test]
fn rogue_and_flooding_publishers_are_refused_and_change_nothing() {
    let dir = scratch("rogue");
    let scenario = config("tests/rogue.toml");
    let mut plain = fleet();
    plain
        .arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.join("plain"));
    let output = run_with_watchdog(plain, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));

    let out = dir.join("rogue");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = cmd.spawn().unwrap();
    // Start the rogue once the run is under way. (The first publisher to answer under the
    // active epoch owns it: a rogue that impersonates it before the controller's first answer
    // could take its place; after that it is refused.)
    let mut domain = None;
    wait_until(Duration::from_secs(60), "the run to start", || {
        domain = domain_of(&out);
        domain.is_some()
    });
    let domain = domain.unwrap();
    wait_for_tick(&domain, 20, Duration::from_secs(60));
    // The whole run takes well under a second in lockstep: hold it (the controller stopped,
    // the sim waits for its commands, well within the lockstep timeout) until the rogue's
    // samples are out, or the run could end before the rogue has sent anything.
    let controller = child_pid(&domain, "fleet-controller");
    unsafe { libc::kill(controller as i32, libc::SIGSTOP) };
    let mut rogue = Command::new(bin("rogue-publisher"))
        .args([&domain, "4"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut said = String::new();
    let mut rogue_out = std::io::BufReader::new(rogue.stdout.take().unwrap());
    std::io::BufRead::read_line(&mut rogue_out, &mut said).unwrap();
    unsafe { libc::kill(controller as i32, libc::SIGCONT) };
    assert_eq!(said.trim(), "publishing", "the rogue did not start");
    let output = wait_with_watchdog(child, Duration::from_secs(180));
    unsafe { libc::kill(rogue.id() as i32, libc::SIGTERM) };
    rogue.wait().unwrap();
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    let s = read_json(&out.join("summary.json"));
    let ignored = &s["samples_ignored"];
    // A foreign epoch, and the active epoch claimed by another publisher, are both refused
    // by epoch; a wrong robot count by count.
    assert!(ignored["epoch"].as_u64().unwrap() > 0, "{ignored}");
    assert!(ignored["robot_count"].as_u64().unwrap() > 0, "{ignored}");
    assert_eq!(s["all_done"], true);
    assert_eq!(s["watchdog_stops"], 0, "the flood did not stall the sim");
    let a = std::fs::read(dir.join("plain/trajectories.csv")).unwrap();
    let b = std::fs::read(out.join("trajectories.csv")).unwrap();
    assert!(a == b, "a rogue publisher changed the run");
    // The rogue was a process of the run's domain too: once it is gone, nothing is left.
    let cleaned = Command::new(bin("fleet"))
        .args(["clean", "--domain", &domain])
        .output()
        .unwrap();
    assert!(cleaned.status.success(), "{}", text(&cleaned.stderr));
    assert_nothing_left(&domain);
}

#[test]
fn two_fleets_side_by_side_never_see_each_other() {
    let dir = scratch("side-by-side");
    let (a, da) = start_run(&config("tests/park-small.toml"), &dir.join("a"), &[]);
    let (b, db) = start_run(&config("tests/park-small.toml"), &dir.join("b"), &[]);
    assert_ne!(da, db);
    let (sa, sb) = (finish(a, &da), finish(b, &db));
    for s in [&sa, &sb] {
        assert_eq!(s["all_done"], true);
        let ignored = &s["samples_ignored"];
        assert_eq!(
            ignored["epoch"], 0,
            "saw the other fleet's commands: {ignored}"
        );
    }
    let ca = std::fs::read(dir.join("a/trajectories.csv")).unwrap();
    let cb = std::fs::read(dir.join("b/trajectories.csv")).unwrap();
    assert!(ca == cb, "two identical lockstep runs side by side differ");
}
