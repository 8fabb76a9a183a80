//! Launching and swapping any program as the controller: `[controller] command` and
//! `[[events]]` swaps' `command` in a scenario, `fleet run --controller "CMD ARGS"`, `fleet
//! swap RUN --controller "CMD ARGS"`, and the bad programs (missing, exiting at once, refused
//! by the sim) named clearly with nothing left behind. "Another program" is the standalone
//! `fleet-controller` binary: the built-in controller as a program of its own.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use fleet_tests::*;

const PARK_SMALL: &str = "tests/park-small.toml";

fn fleet_run(scenario: &Path, out: &Path, args: &[&str]) -> Output {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .arg("--no-plot")
        .args(args);
    run_with_watchdog(cmd, Duration::from_secs(180))
}

fn swap(run: &str, args: &[&str], cwd: Option<&Path>) -> Output {
    let mut cmd = Command::new(bin("fleet"));
    cmd.arg("swap").arg(run).args(args);
    if let Some(dir) = cwd {
        cmd.current_dir(dir);
    }
    run_with_watchdog(cmd, Duration::from_secs(120))
}

/// park-small with `extra` TOML appended, in `dir`.
fn park_small_with(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let base = std::fs::read_to_string(config(PARK_SMALL)).unwrap();
    write_scenario(dir, name, &format!("{base}\n{extra}\n"))
}

#[test]
fn a_program_that_does_not_exist_is_bad_input_and_nothing_starts() {
    let dir = scratch("program-missing");
    let cases: Vec<(PathBuf, Vec<&str>, &str)> = vec![
        (
            config(PARK_SMALL),
            vec!["--controller", "/no/such/controller --gain 2"],
            "/no/such/controller: no such file",
        ),
        (
            config(PARK_SMALL),
            vec!["--controller", "no-such-program-e2e"],
            "not a program found in PATH",
        ),
        (
            config(PARK_SMALL),
            vec!["--controller", "python3 'unclosed"],
            "cannot split it",
        ),
        (
            park_small_with(
                &dir,
                "missing.toml",
                "[controller]\ncommand = [\"bin/missing\"]",
            ),
            vec![],
            "controller.command",
        ),
        (
            park_small_with(&dir, "empty.toml", "[controller]\ncommand = []"),
            vec![],
            "controller.command",
        ),
        (
            park_small_with(
                &dir,
                "words.toml",
                "[controller]\ncommand = \"python3 x.py\"",
            ),
            vec![],
            "controller.command",
        ),
        (
            park_small_with(
                &dir,
                "event.toml",
                "[[events]]\nat = 1.0\nswap-controller = { command = [\"/no/such/ctl\"] }",
            ),
            vec![],
            "events[0].swap-controller.command",
        ),
        (
            config(PARK_SMALL),
            vec!["--set", "controller.command=[\"/bin/true\"]"],
            "--controller",
        ),
    ];
    for (i, (scenario, args, says)) in cases.into_iter().enumerate() {
        let out = dir.join(format!("run-{i}"));
        let output = fleet_run(&scenario, &out, &args);
        let stderr = text(&output.stderr);
        assert_eq!(code(output.status), 2, "{args:?}: {stderr}");
        assert!(
            stderr.contains(says),
            "{args:?}: expected {says:?} in {stderr}"
        );
        // Refused before anything started: no run, no results folder.
        assert!(!text(&output.stdout).contains("fleet: run "), "{args:?}");
        assert!(!out.exists(), "{args:?}: {} was made", out.display());
    }
    // The path is resolved against the scenario's folder, and named so.
    let output = fleet_run(
        &park_small_with(
            &dir,
            "relative.toml",
            "[controller]\ncommand = [\"bin/ctl\"]",
        ),
        &dir.join("relative"),
        &[],
    );
    let expected = format!("{}: no such file", dir.join("bin/ctl").display());
    assert!(
        text(&output.stderr).contains(&expected),
        "{}",
        text(&output.stderr)
    );
}

#[test]
fn a_program_that_exits_at_once_fails_the_run_naming_its_exit_and_log() {
    let dir = scratch("program-exits");
    // Restarted per [supervision] (the epoch's own program each time), then the run fails.
    let out = dir.join("exit-3");
    let output = fleet_run(
        &config(PARK_SMALL),
        &out,
        &["--controller", "sh -c 'echo about to give up >&2; exit 3'"],
    );
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(stderr.contains("exited with code 3"), "{stderr}");
    assert!(
        stderr.contains("about to give up"),
        "the log's last lines: {stderr}"
    );
    assert_nothing_left(&run_id(&text(&output.stdout)));
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    let restarted: Vec<serde_json::Value> = events
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|e| e["event"] == "controller-restarted")
        .collect();
    assert_eq!(restarted.len(), 3, "{events}");
    assert!(
        restarted
            .iter()
            .all(|e| e["program"][0] == "sh" && e["program"][1] == "-c"),
        "a restart runs the failed epoch's program: {events}"
    );

    // /bin/false, with restarts off: the first failure ends the run.
    let scenario = park_small_with(&dir, "never.toml", "[supervision]\nrestart = \"never\"");
    let out = dir.join("false");
    let output = fleet_run(&scenario, &out, &["--controller", "/bin/false"]);
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(
        stderr.contains("`/bin/false`") && stderr.contains("exited with code 1"),
        "{stderr}"
    );
    assert_nothing_left(&run_id(&text(&output.stdout)));
}

#[test]
fn scripted_swaps_to_another_program_and_back_miss_no_tick_and_change_nothing() {
    let dir = scratch("program-scripted");
    // The program's path is relative to the scenario's folder.
    std::fs::create_dir_all(dir.join("bin")).unwrap();
    std::os::unix::fs::symlink(bin("fleet-controller"), dir.join("bin/ctl")).unwrap();
    let swaps = "[[events]]\nat = 2.0\nswap-controller = { command = [\"bin/ctl\"] }\n\
                 [[events]]\nat = 4.0\nswap-controller = { command = \"builtin\" }";
    let swapped = park_small_with(&dir, "swapped.toml", swaps);
    let plain = park_small_with(&dir, "plain.toml", "");
    // Run from another folder: the scenario's folder, not the current one, anchors the path.
    let elsewhere = scratch("program-scripted-cwd");
    let run_in = |scenario: &Path, out: &Path| {
        let mut cmd = fleet();
        cmd.current_dir(&elsewhere)
            .arg("run")
            .arg(scenario)
            .arg("--out")
            .arg(out)
            .arg("--no-plot");
        let output = run_with_watchdog(cmd, Duration::from_secs(180));
        assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
        assert_nothing_left(&run_id(&text(&output.stdout)));
        read_json(&out.join("summary.json"))
    };
    let a = run_in(&plain, &dir.join("plain"));
    let b = run_in(&swapped, &dir.join("swapped"));
    assert_eq!(a["swaps"].as_array().unwrap().len(), 0);
    let swaps = b["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 2, "{b:#}");
    let ctl = dir.join("bin/ctl").display().to_string();
    assert_eq!(swaps[0]["from_program"], "builtin");
    assert_eq!(swaps[0]["to_program"], serde_json::json!([ctl]));
    assert_eq!(swaps[1]["from_program"], serde_json::json!([ctl]));
    assert_eq!(swaps[1]["to_program"], "builtin");
    assert!(swaps.iter().all(|s| s["missed_ticks"] == 0), "{swaps:?}");
    // The same law behind the same handover: not one bit of the run changed.
    let plain_csv = std::fs::read(dir.join("plain/trajectories.csv")).unwrap();
    let swapped_csv = std::fs::read(dir.join("swapped/trajectories.csv")).unwrap();
    assert!(
        plain_csv == swapped_csv,
        "the swaps changed the trajectories"
    );
    // The frozen copy names the program by its absolute path.
    let frozen = std::fs::read_to_string(dir.join("swapped/scenario.toml")).unwrap();
    assert!(
        frozen.contains(&format!("command = [\"{ctl}\"]")),
        "{frozen}"
    );
    let events = std::fs::read_to_string(dir.join("swapped/events.jsonl")).unwrap();
    assert!(
        events.contains(&format!("\"to_program\":[\"{ctl}\"]")),
        "{events}"
    );
}

#[test]
fn fleet_swap_to_another_program_and_back_in_realtime() {
    let dir = scratch("program-swap-cli");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    // Relative to fleet swap's own folder.
    let release = bin_dir();
    let ok = swap(
        &domain,
        &["--controller", "./fleet-controller"],
        Some(&release),
    );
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
    // fleet list names the program in charge.
    let ctl = release.join("fleet-controller").display().to_string();
    wait_until(
        Duration::from_secs(10),
        "fleet list to show the program",
        || {
            let mut list = Command::new(bin("fleet"));
            list.arg("list");
            let listed = text(&run_with_watchdog(list, Duration::from_secs(30)).stdout);
            listed
                .lines()
                .any(|l| l.contains(&domain) && l.ends_with(&ctl))
        },
    );
    // A program that cannot be found is bad input, refused by fleet swap itself.
    let missing = swap(
        &domain,
        &["--controller", "./no-such-controller"],
        Some(&release),
    );
    assert_eq!(code(missing.status), 2, "{}", text(&missing.stderr));
    assert!(
        text(&missing.stderr).contains("no such file"),
        "{}",
        text(&missing.stderr)
    );
    // One that exits at once leaves epoch 2 in charge, and fleet swap says why.
    let failed = swap(&domain, &["--controller", "/bin/false"], None);
    assert_eq!(code(failed.status), 1, "{}", text(&failed.stdout));
    let stderr = text(&failed.stderr);
    assert!(
        stderr.contains("epoch 2 stays in charge") && stderr.contains("exited with code 1"),
        "{stderr}"
    );
    let back = swap(
        &domain,
        &[
            "--controller",
            "builtin",
            "--set",
            "controller.parking.k1=0.6",
        ],
        None,
    );
    assert_eq!(code(back.status), 0, "{}", text(&back.stderr));
    assert!(
        text(&back.stdout).contains("epoch 4 is in charge"),
        "{}",
        text(&back.stdout)
    );
    // A --scenario file's [controller] command, relative to that file's folder.
    std::fs::create_dir_all(dir.join("bin")).unwrap();
    std::os::unix::fs::symlink(bin("fleet-controller"), dir.join("bin/ctl")).unwrap();
    let gains = write_scenario(
        &dir,
        "gains.toml",
        "[controller]\ncommand = [\"bin/ctl\"]\n[controller.parking]\nk1 = 0.7\n",
    );
    let from_file = swap(&domain, &["--scenario", gains.to_str().unwrap()], None);
    assert_eq!(code(from_file.status), 0, "{}", text(&from_file.stderr));
    assert!(text(&from_file.stdout).contains("epoch 5 is in charge"));

    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 3, "{s:#}");
    assert!(swaps.iter().all(|w| w["missed_ticks"] == 0), "{swaps:?}");
    let linked = dir.join("bin/ctl").display().to_string();
    assert_eq!(swaps[2]["to_program"], serde_json::json!([linked]));
    assert_eq!(swaps[0]["to_program"], serde_json::json!([ctl]));
    assert_eq!(swaps[1]["from_program"], serde_json::json!([ctl]));
    assert_eq!(swaps[1]["to_program"], "builtin");
    let frozen = std::fs::read_to_string(out.join("scenario-e2.toml")).unwrap();
    assert!(
        frozen.contains(&format!("command = [\"{ctl}\"]")),
        "{frozen}"
    );
}

/// `wrong-controller MODE` as a `--controller` command.
fn wrong(mode: &str) -> String {
    format!("{} {mode}", bin("wrong-controller").display())
}

#[test]
fn a_program_the_sim_refuses_is_named_at_once_at_the_start_and_at_a_swap() {
    let dir = scratch("program-refused");
    // At the start: the run fails naming the refusal, long before its startup timeout (a
    // day here: the watchdog would end the test first).
    let out = dir.join("start");
    let output = fleet_run(
        &config(PARK_SMALL),
        &out,
        &[
            "--controller",
            &wrong("wrong-layout"),
            "--startup-timeout",
            "86400",
        ],
    );
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(
        stderr.contains("epoch 1 (")
            && stderr.contains("was refused by the sim")
            && stderr.contains("another layout fingerprint"),
        "{stderr}"
    );
    assert_nothing_left(&run_id(&text(&output.stdout)));

    // At a swap: the old controller stays in charge, fleet swap says why.
    let out = dir.join("swap");
    let (child, domain) = start_run(
        &config("tests/long-realtime.toml"),
        &out,
        &["--startup-timeout", "86400"],
    );
    let refused = swap(&domain, &["--controller", &wrong("future-tick")], None);
    assert_eq!(code(refused.status), 1, "{}", text(&refused.stdout));
    let stderr = text(&refused.stderr);
    assert!(
        stderr.contains("epoch 1 stays in charge")
            && stderr.contains("epoch 2 (")
            && stderr.contains("ticks the sim has not published"),
        "{stderr}"
    );
    let layout = swap(&domain, &["--controller", &wrong("wrong-layout")], None);
    assert_eq!(code(layout.status), 1);
    assert!(text(&layout.stderr).contains("another layout fingerprint"));
    assert_eq!(record_of(&out).unwrap()["active_epoch"], 1);
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["swaps"].as_array().unwrap().len(), 0);
    assert_eq!(
        s["watchdog_stops"], 0,
        "the old controller kept the fleet going"
    );
}

#[test]
fn a_program_whose_wire_types_are_not_ours_is_named_not_waited_for() {
    let dir = scratch("program-wrong-types");
    let scenario = park_small_with(&dir, "never.toml", "[supervision]\nrestart = \"never\"");
    let out = dir.join("run");
    let output = fleet_run(&scenario, &out, &["--controller", &wrong("wrong-types")]);
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    // iceoryx2 refuses to open the state service with other types; the manager shows why.
    assert!(
        stderr.contains("exited with code 1") && stderr.contains("IncompatibleTypes"),
        "{stderr}"
    );
    assert_nothing_left(&run_id(&text(&output.stdout)));
}

#[test]
fn fleet_check_refuses_the_programs_fleet_run_refuses() {
    let dir = scratch("check-programs");
    let folder = dir.join("a-folder");
    std::fs::create_dir_all(&folder).unwrap();
    let cases = [
        (
            "missing.toml",
            "[controller]\ncommand = [\"/no/such/controller\"]".to_owned(),
        ),
        (
            "folder.toml",
            format!(
                "[controller]\ncommand = [{:?}]",
                folder.display().to_string()
            ),
        ),
    ];
    for (name, extra) in cases {
        let scenario = park_small_with(&dir, name, &extra);
        let mut cmd = fleet();
        cmd.arg("check").arg(&scenario);
        let checked = run_with_watchdog(cmd, Duration::from_secs(30));
        let stderr = text(&checked.stderr);
        assert_eq!(code(checked.status), 2, "{name}: {stderr}");
        assert!(stderr.contains("controller.command"), "{name}: {stderr}");
    }
}
