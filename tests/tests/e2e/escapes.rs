//! Nothing a controller does escapes the run: the processes it starts are stopped with it
//! (in its process group, or out of it) and named; one huge or endless log is bounded in
//! the log file, in events.jsonl and on the terminal; a controller that hangs while it hands
//! over at a swap is killed while its successor drives on.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use fleet_tests::*;

/// An executable shell script `name` in `dir`.
fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = write_scenario(dir, name, &format!("#!/bin/sh\n{body}\n"));
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
    path
}

/// A minute's realtime run (tests/long-realtime.toml) of the fixture controller misbehaving
/// as `fixture` says: its process and domain.
fn start_fixture_run(out: &Path, fixture: &str) -> (std::process::Child, String) {
    let program = bin("fixture-controller");
    start_run_with_env(
        &config("tests/long-realtime.toml"),
        out,
        &["--controller-bin", program.to_str().unwrap()],
        &[("FLEET_FIXTURE", fixture)],
    )
}

fn events(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn what_a_controller_starts_is_stopped_with_it_in_its_group_or_out_of_it_and_named() {
    let dir = scratch("escapes-children");
    let out = dir.join("run");
    // Unusual durations: the test finds these processes, and only these, by them.
    let (stays, leaves) = (
        format!("98765.{}", std::process::id()),
        format!("98766.{}", std::process::id()),
    );
    let controller = script(
        &dir,
        "controller.sh",
        &format!(
            "sleep {stays} &\nsetsid sleep {leaves} &\nexec {} \"$@\"",
            bin("fleet-controller").display()
        ),
    );
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--no-plot")
        .arg("--controller")
        .arg(&controller);
    run_to_success(
        cmd,
        "a run whose controller starts processes",
        Duration::from_secs(180),
    );
    for arg in [&stays, &leaves] {
        assert!(
            processes_with_arg(arg).is_empty(),
            "`sleep {arg}` outlived the run: {:?}",
            processes_with_arg(arg)
        );
    }
    let stopped: Vec<serde_json::Value> = events(&out)
        .into_iter()
        .filter(|e| e["event"] == "stray-stopped")
        .collect();
    let named = |arg: &str, how: &str| {
        stopped.iter().any(|e| {
            e["command"].as_str().is_some_and(|c| c.contains(arg))
                && e["how"].as_str().is_some_and(|h| h.contains(how))
        })
    };
    assert!(named(&stays, "process group of"), "{stopped:#?}");
    assert!(named(&leaves, "left its process group"), "{stopped:#?}");
}

#[test]
fn one_huge_log_line_is_bounded_everywhere_and_its_tail_survives_bad_utf8() {
    let dir = scratch("escapes-huge-log");
    let out = dir.join("run");
    // 40 MB on one line, then bytes that are not UTF-8, then the last words; exit 3.
    let controller = script(
        &dir,
        "controller.sh",
        "head -c 40000000 /dev/zero | tr '\\000' x\nprintf '\\nbad \\377\\376 bytes\\nlast words\\n' >&2\nexit 3",
    );
    let scenario = write_scenario(
        &dir,
        "never.toml",
        &format!(
            "{}\n[supervision]\nrestart = \"never\"\n",
            std::fs::read_to_string(config("tests/park-small.toml")).unwrap()
        ),
    );
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .arg("--no-plot")
        .arg("--controller")
        .arg(&controller);
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 1, "{}", text(&output.stderr));
    let stderr = text(&output.stderr);
    assert!(
        stderr.len() < 64 << 10,
        "the terminal got {} bytes",
        stderr.len()
    );
    assert!(
        stderr.contains("last words") && stderr.contains("bad \u{fffd}\u{fffd} bytes"),
        "the log's tail is quoted, bad bytes replaced: {stderr}"
    );
    let events = std::fs::metadata(out.join("events.jsonl")).unwrap().len();
    assert!(events < 256 << 10, "events.jsonl is {events} bytes");
    let log = out.join("controller-e1.log");
    let (now, before) = (
        std::fs::metadata(&log).unwrap().len(),
        std::fs::metadata(out.join("controller-e1.log.1"))
            .unwrap()
            .len(),
    );
    let limit = 16 << 20;
    assert!(
        now <= limit && before <= limit,
        "the log is bounded: {now} + {before} bytes"
    );
    let head = std::fs::read(&log).unwrap();
    assert!(
        head.starts_with(b"[fleet: this log reached its limit"),
        "rotated, saying so"
    );
}

#[test]
fn a_controller_that_hangs_handing_over_is_killed_and_its_successor_misses_no_tick() {
    let dir = scratch("escapes-hung-freeze");
    let out = dir.join("run");
    let (child, domain) = start_fixture_run(&out, "hang-in-freeze");
    let first = child_pid(&domain, "fixture-controller");
    let swap = |args: &[&str]| {
        let mut cmd = Command::new(bin("fleet"));
        cmd.arg("swap").arg(&domain).args(args);
        run_with_watchdog(cmd, Duration::from_secs(90))
    };
    let lost = swap(&[]);
    assert_eq!(code(lost.status), 0, "{}", text(&lost.stderr));
    assert!(
        text(&lost.stdout).contains("epoch 2 is in charge"),
        "{}",
        text(&lost.stdout)
    );
    assert!(
        text(&lost.stderr).contains("the handover was lost"),
        "the answer says so: {}",
        text(&lost.stderr)
    );
    assert!(
        !std::path::Path::new(&format!("/proc/{first}")).exists()
            || std::fs::read_to_string(format!("/proc/{first}/stat"))
                .is_ok_and(|s| s.contains(") Z")),
        "the hung controller was killed"
    );
    // Its ports are free again: more swaps go as ever (a hung one held a publisher each).
    for epoch in 3..=5 {
        let next = swap(&[]);
        assert_eq!(code(next.status), 0, "{}", text(&next.stderr));
        assert!(
            text(&next.stdout).contains(&format!("epoch {epoch} is in charge")),
            "{}",
            text(&next.stdout)
        );
        assert!(
            !text(&next.stderr).contains("lost"),
            "{}",
            text(&next.stderr)
        );
    }
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 4, "{s:#}");
    for swap in swaps {
        assert_eq!(swap["missed_ticks"], 0, "{swaps:?}");
    }
    assert_eq!(
        s["controller_restarts"], 0,
        "the successor was never taken for hung: {s:#}"
    );
    assert!(events(&out)
        .iter()
        .any(|e| e["event"] == "retired-controller-killed"));
}

#[test]
fn a_swaps_controller_that_fails_at_once_is_rolled_back_to_the_one_it_replaced() {
    let dir = scratch("escapes-rollback");
    let out = dir.join("run");
    let (child, domain) = start_fixture_run(&out, "broken-gain");
    let mut cmd = Command::new(bin("fleet"));
    cmd.arg("swap")
        .arg(&domain)
        .args(["--set", "controller.parking.k1=0.77"]);
    let failed = run_with_watchdog(cmd, Duration::from_secs(90));
    let stderr = text(&failed.stderr);
    assert_eq!(code(failed.status), 1, "{}{stderr}", text(&failed.stdout));
    assert!(stderr.contains("the swap is rolled back"), "{stderr}");
    wait_until(Duration::from_secs(20), "the restart to take over", || {
        record_of(&out).is_some_and(|r| r["active_epoch"] == 3)
    });
    // The restart runs the settings epoch 1 ran: it drives on (no second failure).
    std::thread::sleep(Duration::from_secs(2));
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["controller_restarts"], 1, "{s:#}");
    let events = events(&out);
    assert!(events.iter().any(|e| e["event"] == "swap-rolled-back"));
    let failures: Vec<_> = events
        .iter()
        .filter(|e| e["event"] == "controller-failed")
        .map(|e| e["epoch"].clone())
        .collect();
    assert_eq!(
        failures,
        vec![serde_json::json!(2)],
        "only the swapped-in epoch failed: the restart runs epoch 1's settings"
    );
}
