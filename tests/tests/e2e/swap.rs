//! Live controller swaps through the real binaries: scripted in the scenario, and from the
//! command line against a running fleet.

use std::process::Command;
use std::time::Duration;

use fleet_tests::*;

fn run(scenario: &str, out: &std::path::Path) -> serde_json::Value {
    let mut cmd = fleet();
    cmd.arg("run").arg(config(scenario)).arg("--out").arg(out);
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    read_json(&out.join("summary.json"))
}

#[test]
fn an_identical_settings_swap_leaves_a_lockstep_run_byte_identical() {
    let dir = scratch("swap-identical");
    let plain = run("obstacles.toml", &dir.join("plain"));
    let swapped = run("tests/swap-identical.toml", &dir.join("swapped"));
    let swaps = swapped["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{swapped:#}");
    assert_eq!(
        swaps[0]["at_tick"], 500,
        "first tick with t >= 10 s at 50 Hz"
    );
    assert_eq!(
        (
            swaps[0]["from_epoch"].as_u64(),
            swaps[0]["to_epoch"].as_u64()
        ),
        (Some(1), Some(2))
    );
    assert_eq!(swaps[0]["missed_ticks"], 0);
    assert_eq!(plain["swaps"].as_array().unwrap().len(), 0);
    let a = std::fs::read(dir.join("plain/trajectories.csv")).unwrap();
    let b = std::fs::read(dir.join("swapped/trajectories.csv")).unwrap();
    assert!(
        a == b,
        "the swap changed the trajectories: the tracker state was not handed over exactly"
    );
    // The timeline says what happened.
    let events = std::fs::read_to_string(dir.join("swapped/events.jsonl")).unwrap();
    assert!(
        events.contains("\"swap-requested\"") && events.contains("\"swap-done\""),
        "{events}"
    );
}

#[test]
fn scripted_gain_swaps_take_effect_on_time_with_no_missed_tick() {
    let dir = scratch("swap-gains");
    let s = run("tests/swap-gains.toml", &dir.join("run"));
    let swaps = s["swaps"].as_array().unwrap();
    let ticks: Vec<_> = swaps
        .iter()
        .map(|w| w["at_tick"].as_u64().unwrap())
        .collect();
    assert_eq!(ticks, [150, 300]);
    assert!(swaps.iter().all(|w| w["missed_ticks"] == 0), "{swaps:?}");
    assert_eq!(swaps[1]["to_epoch"], 3);
    assert_eq!(s["all_done"], true);
    assert_eq!(s["watchdog_stops"], 0);
}

fn swap(run: &str, args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(bin("fleet"));
    cmd.arg("swap").arg(run).args(args);
    run_with_watchdog(cmd, Duration::from_secs(90))
}

#[test]
fn fleet_swap_hands_a_running_realtime_fleet_to_a_new_controller() {
    let dir = scratch("swap-cli");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    // fleet list shows it.
    let listed = run_with_watchdog(
        {
            let mut c = Command::new(bin("fleet"));
            c.arg("list");
            c
        },
        Duration::from_secs(30),
    );
    assert!(
        text(&listed.stdout).contains(&domain),
        "{}",
        text(&listed.stdout)
    );

    let ok = swap(&domain, &["--set", "controller.parking.k1=0.8"]);
    assert_eq!(
        code(ok.status),
        0,
        "{}{}",
        text(&ok.stdout),
        text(&ok.stderr)
    );
    assert!(
        text(&ok.stdout).contains("epoch 2 is in charge"),
        "{}",
        text(&ok.stdout)
    );
    wait_until(
        Duration::from_secs(10),
        "the registry to show epoch 2",
        || record_of(&out).is_some_and(|r| r["active_epoch"] == 2),
    );

    // Bad settings never start a controller: refused as bad input, epoch 2 stays.
    let bad = swap(&domain, &["--set", "controller.parking.k1=-1"]);
    assert_eq!(code(bad.status), 2, "{}", text(&bad.stderr));
    assert!(
        text(&bad.stderr).contains("controller.parking.k1"),
        "{}",
        text(&bad.stderr)
    );
    // Refused by `fleet swap` itself (bad input), before the run is asked anything.
    let not_controller = swap(&domain, &["--set", "world.friction=0.1"]);
    assert_eq!(code(not_controller.status), 2);
    assert!(
        text(&not_controller.stderr).contains("only controller.*"),
        "{}",
        text(&not_controller.stderr)
    );
    let no_run = swap("no-such-run", &[]);
    assert_eq!(code(no_run.status), 2);

    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{s:#}");
    assert_eq!(swaps[0]["to_epoch"], 2);
    assert_eq!(swaps[0]["missed_ticks"], 0, "{swaps:?}");
}

#[test]
fn a_swap_to_a_controller_that_fails_to_come_up_keeps_the_old_one() {
    let dir = scratch("swap-fails");
    let out = dir.join("run");
    let fixture = bin("fixture-controller");
    let (child, domain) = start_run_with_env(
        &config("tests/long-realtime.toml"),
        &out,
        &["--controller-bin", fixture.to_str().unwrap()],
        &[("FLEET_FIXTURE", "crash-on-swap")],
    );
    let failed = swap(&domain, &[]);
    assert_eq!(code(failed.status), 1, "{}", text(&failed.stdout));
    let stderr = text(&failed.stderr);
    assert!(
        stderr.contains("epoch 1 stays in charge") && stderr.contains("failing on purpose"),
        "{stderr}"
    );
    assert_eq!(record_of(&out).unwrap()["active_epoch"], 1);
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143);
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["swaps"].as_array().unwrap().len(), 0);
    assert_eq!(
        s["watchdog_stops"], 0,
        "the old controller kept the fleet going"
    );
}
