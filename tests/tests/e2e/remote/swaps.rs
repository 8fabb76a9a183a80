//! Swaps of a remote group (scripted and `fleet swap`), carried out on the join's side, and
//! a hung remote controller found by its join.

use std::time::Duration;

use fleet_tests::*;

use super::*;

/// A scripted identical-settings swap of the remote group in lockstep: its join starts the
/// standby in its own domain beside the controller in charge, which hands over there and
/// exits 0 (the join goes on); the trajectories are byte-identical to the run without the
/// swap, the swap misses no tick, the group was never restarted. The join runs a program of
/// its own (the fixture, which is the built-in controller when it does not misbehave): the
/// results name it, not the scenario's built-in one.
#[test]
fn a_scripted_swap_of_a_remote_group_is_bumpless_and_byte_identical() {
    let dir = scratch("remote-scripted-swap");
    let plain_out = dir.join("plain");
    let mut plain = fleet();
    plain
        .arg("run")
        .arg(scenario(&dir, "local"))
        .arg("--out")
        .arg(&plain_out)
        .arg("--no-plot");
    run_to_success(plain, "the run without the swap", LIMIT);

    let endpoint = free_endpoint();
    let out = dir.join("swapped");
    let events = "[[events]]\nat = 2.0\nswap-controller = { group = \"away\", set = {} }";
    let mut run = fleet();
    run.arg("run")
        .arg(scenario_with(&dir, "remote", events))
        .arg("--out")
        .arg(&out)
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let fixture = bin("fixture-controller").display().to_string();
    let joining = join(&endpoint, &dir.join("join"), &["--controller", &fixture]);
    let joined = run_with_watchdog(joining, LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(
        code(joined.status),
        0,
        "join:\n{join_out}\n{}",
        text(&joined.stderr)
    );
    assert!(
        join_out.contains("epoch 2 handed over to epoch 3"),
        "the old controller handed over on the join's side:\n{join_out}"
    );
    let summary = read_json(&out.join("summary.json"));
    let swaps = summary["swaps"].as_array().cloned().unwrap_or_default();
    assert_eq!(swaps.len(), 1, "{summary:#}");
    assert_eq!(
        (
            swaps[0]["from_epoch"].as_u64(),
            swaps[0]["to_epoch"].as_u64()
        ),
        (Some(2), Some(3)),
        "{swaps:?}"
    );
    assert_eq!(swaps[0]["missed_ticks"], 0, "{swaps:?}");
    let ran = serde_json::json!([fixture]);
    assert_eq!(swaps[0]["from_program"], ran, "{swaps:?}");
    assert_eq!(swaps[0]["to_program"], ran, "{swaps:?}");
    let away = group_of(&summary, "away");
    assert_eq!(away["restarts"], 0, "a swap is not a restart: {away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    assert_eq!(away["program"], ran, "{away}");
    assert_eq!(
        away["programs"],
        serde_json::json!([[fixture], [fixture]]),
        "{away}"
    );
    let row = run_out
        .lines()
        .find(|l| l.trim_start().starts_with("away "))
        .unwrap_or_else(|| panic!("no row for away:\n{run_out}"));
    assert!(row.contains(&fixture), "the report names what ran: {row}");
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(
        events.lines().any(|l| l.contains("\"controller-started\"")
            && l.contains("\"away\"")
            && l.contains(&fixture)),
        "{events}"
    );
    let a = std::fs::read(plain_out.join("trajectories.csv")).unwrap();
    let b = std::fs::read(out.join("trajectories.csv")).unwrap();
    assert!(a == b, "the remote swap changed the trajectories");
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// `fleet swap RUN --group away --controller ./remote-ctl` of a live realtime run: the program
/// is found by the join on its host (relative to its folder, not fleet swap's); the manager
/// orders the standby from the join, activates it, the old one hands over on the join's side;
/// `fleet swap` says which epoch took charge, the swap record shows no missed tick, the join
/// exits 0 at the end.
#[test]
fn fleet_swap_of_a_remote_group_hands_over_on_the_joins_side() {
    let dir = scratch("remote-cli-swap");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let run = start(realtime_run(&dir, &out, &endpoint, 8));
    // The "remote host"'s folder holds the program the swap names (relative to it: only the
    // join can resolve it); the fixture is the built-in controller after the group's first
    // epoch.
    let host = dir.join("remote-host");
    std::fs::create_dir_all(&host).unwrap();
    std::os::unix::fs::symlink(bin("fixture-controller"), host.join("remote-ctl")).unwrap();
    let mut joining = join(&endpoint, &dir.join("join"), &[]);
    joining.current_dir(&host);
    let joined = start(joining);
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let domain = domain_of(&out).unwrap();
    wait_for_tick(&domain, 50, Duration::from_secs(30));
    let mut swap = fleet();
    swap.args([
        "swap",
        &domain,
        "--group",
        "away",
        "--set",
        "controller.parking.k1=0.9",
        "--controller",
        "./remote-ctl",
    ]);
    let swapped = run_with_watchdog(swap, LIMIT);
    let swap_out = text(&swapped.stdout);
    assert_eq!(
        code(swapped.status),
        0,
        "{swap_out}\n{}",
        text(&swapped.stderr)
    );
    assert!(swap_out.contains("epoch 3 is in charge"), "{swap_out}");
    let joined = wait_with_watchdog(joined, LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(
        code(joined.status),
        0,
        "join:\n{join_out}\n{}",
        text(&joined.stderr)
    );
    assert!(
        join_out.contains("epoch 2 handed over to epoch 3"),
        "{join_out}"
    );
    let summary = read_json(&out.join("summary.json"));
    let swaps = summary["swaps"].as_array().cloned().unwrap_or_default();
    assert_eq!(swaps.len(), 1, "{summary:#}");
    assert_eq!(swaps[0]["to_epoch"], 3, "{swaps:?}");
    assert_eq!(swaps[0]["missed_ticks"], 0, "{swaps:?}");
    assert_eq!(
        swaps[0]["to_program"],
        serde_json::json!(["./remote-ctl"]),
        "{swaps:?}"
    );
    let away = group_of(&summary, "away");
    assert_eq!(away["restarts"], 0, "{away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    // The standby ran with the swap's settings, written on the join's side.
    let frozen = std::fs::read_to_string(dir.join("join").join("scenario-e3.toml")).unwrap();
    assert!(frozen.contains("0.9"), "{frozen}");
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// A remote controller that hangs (alive, no command) is found by its join: no command from
/// it for a second while states arrive; the join kills it and reports the exit, the manager
/// restarts the group through the join under a new epoch (one restart), the other group is
/// untouched, the run and the join complete, nothing is left.
#[test]
fn a_hung_remote_controller_is_killed_by_its_join_and_restarted() {
    let dir = scratch("remote-hang");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let run = start(realtime_run(&dir, &out, &endpoint, 8));
    let fixture = bin("fixture-controller").display().to_string();
    let mut joining = join(&endpoint, &dir.join("join"), &["--controller", &fixture]);
    joining.env("FLEET_FIXTURE", "hang-after:40@away");
    let joined = run_with_watchdog(joining, LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    let join_err = text(&joined.stderr);
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(code(joined.status), 0, "join:\n{join_out}\n{join_err}");
    assert!(join_err.contains("killed as hung"), "{join_err}");
    let summary = read_json(&out.join("summary.json"));
    let away = group_of(&summary, "away");
    let home = group_of(&summary, "home");
    assert_eq!(away["restarts"], 1, "{away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    // The join's program ran both epochs (its restart too), not the scenario's built-in.
    assert_eq!(away["program"], serde_json::json!([fixture]), "{away}");
    assert_eq!(
        away["programs"],
        serde_json::json!([[fixture], [fixture]]),
        "{away}"
    );
    assert_eq!(home["restarts"], 0, "{home}");
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(
        events.contains("stopped answering") && events.contains("killed by its join"),
        "the manager says why:\n{events}"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}
