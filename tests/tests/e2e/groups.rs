//! Controller groups on one host, through the real binaries: several controller processes
//! each drive their own robots of one fleet. Split into groups with identical settings, a
//! lockstep run is byte-identical to the one-group run (serial and pipelined, and across a
//! scripted swap of one group); a crash or a hang in one group stops and restarts only that
//! group while the others drive on; realtime misses are counted per group; `fleet swap
//! --group`, `fleet list` and summary.json speak of groups.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::Duration;

use fleet_tests::*;

/// `base`'s text (a config) with `groups` (TOML: `[[controllers]]` and maybe `[[events]]`)
/// appended, written to `dir/name`.
fn with_groups(dir: &Path, name: &str, base: &str, groups: &str) -> PathBuf {
    let text = std::fs::read_to_string(config(base)).unwrap();
    write_scenario(dir, name, &format!("{text}\n{groups}"))
}

/// Two groups: `a` with robot 0, `b` with the rest, both run by `command` (TOML), if any.
fn two_groups(command: Option<&str>) -> String {
    let command = command.map_or(String::new(), |c| format!("command = {c}\n"));
    format!(
        "[[controllers]]\nname = \"a\"\nrobots = [0]\n{command}\n\
         [[controllers]]\nname = \"b\"\nrobots = \"rest\"\n{command}"
    )
}

/// The fixture controller as a group's `command` (TOML).
fn fixture_command() -> String {
    format!("[{:?}]", bin("fixture-controller").display().to_string())
}

/// `fleet run SCENARIO --out DIR/NAME ARGS…` to exit 0, nothing left; its summary.
fn run_ok(dir: &Path, name: &str, scenario: &Path, args: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(&out)
        .args(args);
    run_to_success(cmd, name, Duration::from_secs(240));
    read_json(&out.join("summary.json"))
}

fn csv(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name).join("trajectories.csv")).unwrap()
}

/// summary.json's group named `name`.
fn group<'a>(s: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    s["groups"]
        .as_array()
        .unwrap_or_else(|| panic!("no groups in {s:#}"))
        .iter()
        .find(|g| g["name"] == name)
        .unwrap_or_else(|| panic!("no group {name} in {s:#}"))
}

#[test]
fn two_builtin_groups_with_identical_settings_are_byte_identical_to_one_group() {
    let dir = scratch("groups-identical");
    let split = with_groups(&dir, "split.toml", "obstacles.toml", &two_groups(None));
    for (tag, args) in [
        ("serial", &[][..]),
        ("pipelined", &["--set", "timing.pipeline=true"][..]),
    ] {
        let one = run_ok(&dir, &format!("one-{tag}"), &config("obstacles.toml"), args);
        let two = run_ok(&dir, &format!("two-{tag}"), &split, args);
        assert!(
            csv(&dir, &format!("one-{tag}")) == csv(&dir, &format!("two-{tag}")),
            "{tag}: two groups of the built-in controller changed the trajectories"
        );
        assert_eq!(one["groups"].as_array().unwrap().len(), 1, "{one:#}");
        assert_eq!(one["groups"][0]["name"], "fleet");
        let (a, b) = (group(&two, "a"), group(&two, "b"));
        assert_eq!(a["robots"], serde_json::json!([0]), "{two:#}");
        assert_eq!(b["robots"], serde_json::json!([1, 2]), "{two:#}");
        assert_eq!(
            a["epochs"],
            serde_json::json!([1]),
            "group g's first epoch is g + 1"
        );
        assert_eq!(b["epochs"], serde_json::json!([2]));
        assert_eq!(
            (a["restarts"].as_u64(), b["restarts"].as_u64()),
            (Some(0), Some(0))
        );
        assert_eq!(a["program"], "builtin", "{two:#}");
        let per_robot: Vec<&str> = two["per_robot"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["group"].as_str().unwrap())
            .collect();
        assert_eq!(per_robot, ["a", "b", "b"]);
        assert_eq!(two["all_done"], true, "{two:#}");
    }
    // Each group's controller was started with its own group and first epoch.
    let log = std::fs::read_to_string(dir.join("two-serial/controller-e2.log")).unwrap();
    assert!(log.contains("group=b"), "{log}");
}

#[test]
fn two_groups_with_avoidance_cross_a_circle_byte_identical_to_one_group() {
    // Fifty robots meet in the centre: every one's avoidance reads neighbours of both groups,
    // all cooperative (both groups run avoidance), as in one group.
    let dir = scratch("groups-circle");
    let groups = "[[controllers]]\nname = \"even\"\nrobots = [\"0-24\"]\n\n\
                  [[controllers]]\nname = \"odd\"\nrobots = \"rest\"\n";
    let split = with_groups(&dir, "split.toml", "circle.toml", groups);
    let args = [
        "--set",
        "controller.avoidance.enabled=true",
        "--set",
        "scenario.duration=30",
    ];
    run_ok(&dir, "one", &config("circle.toml"), &args);
    let two = run_ok(&dir, "two", &split, &args);
    assert!(
        csv(&dir, "one") == csv(&dir, "two"),
        "avoidance across two groups changed the trajectories"
    );
    assert_eq!(group(&two, "odd")["robots"].as_array().unwrap().len(), 25);
}

#[test]
fn a_scripted_swap_of_one_group_to_identical_settings_is_byte_identical_and_misses_nothing() {
    let dir = scratch("groups-scripted-swap");
    let groups = two_groups(None);
    let plain = with_groups(&dir, "plain.toml", "obstacles.toml", &groups);
    let swap = "[[events]]\nat = 10.0\nswap-controller = { group = \"b\", set = {} }\n";
    let swapped = with_groups(
        &dir,
        "swapped.toml",
        "obstacles.toml",
        &format!("{groups}\n{swap}"),
    );
    run_ok(&dir, "plain", &plain, &[]);
    let s = run_ok(&dir, "swapped", &swapped, &[]);
    assert!(
        csv(&dir, "plain") == csv(&dir, "swapped"),
        "the swap of group b changed the trajectories"
    );
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{s:#}");
    assert_eq!(swaps[0]["group"], "b");
    assert_eq!(
        (
            swaps[0]["from_epoch"].as_u64(),
            swaps[0]["to_epoch"].as_u64()
        ),
        (Some(2), Some(3)),
        "the run's next epoch after groups 1 and 2"
    );
    assert_eq!(swaps[0]["missed_ticks"], 0);
    assert_eq!(
        group(&s, "a")["epochs"],
        serde_json::json!([1]),
        "a was not swapped"
    );
    assert_eq!(group(&s, "b")["epochs"], serde_json::json!([2, 3]));
    assert_eq!(
        group(&s, "b")["programs"],
        serde_json::json!(["builtin", "builtin"]),
        "a program per epoch: {s:#}"
    );
    let events = std::fs::read_to_string(dir.join("swapped/events.jsonl")).unwrap();
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"swap-done\"") && l.contains("\"group\":\"b\"")),
        "{events}"
    );
}

/// The venv `scripts/test python` makes, if it has the Python package's dependencies; the
/// package itself is taken from the source tree (PYTHONPATH).
fn python() -> Option<PathBuf> {
    let python = repo_root().join("target/venv/bin/python3");
    let ok = Command::new(&python)
        .args(["-c", "import numpy, iceoryx2"])
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(python)
}

#[test]
fn a_builtin_group_and_a_python_group_park_every_robot() {
    let Some(python) = python() else {
        eprintln!("skipped: no target/venv with numpy and iceoryx2 (scripts/test python makes it)");
        return;
    };
    let dir = scratch("groups-python");
    let park = repo_root().join("examples/python/park.py");
    let groups = format!(
        "[[controllers]]\nname = \"builtin\"\nrobots = \"rest\"\n\n\
         [[controllers]]\nname = \"python\"\nrobots = [0, 3]\ncommand = [{:?}, {:?}]\n",
        python.display().to_string(),
        park.display().to_string()
    );
    let scenario = with_groups(&dir, "mixed.toml", "tests/park-small.toml", &groups);
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.env("PYTHONPATH", repo_root().join("python"));
    cmd.arg("run").arg(&scenario).arg("--out").arg(&out);
    run_to_success(cmd, "groups-python", Duration::from_secs(240));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["all_done"], true, "{s:#}");
    let py = group(&s, "python");
    assert_eq!(py["tasks_done"], 2, "{s:#}");
    assert!(py["program"].to_string().contains("park.py"), "{py:#}");
    assert_eq!(group(&s, "builtin")["tasks_done"], 2);
}

/// `fleet run SCENARIO` with `FLEET_FIXTURE=fixture` (the fixture misbehaves in the group it
/// names only), started and returned.
fn start_with_fixture(scenario: &Path, out: &Path, fixture: &str) -> (Child, String) {
    start_run_with_env(scenario, out, &[], &[("FLEET_FIXTURE", fixture)])
}

fn finish(child: Child, domain: &str, out: &Path) -> (serde_json::Value, String) {
    let output = wait_with_watchdog(child, Duration::from_secs(240));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 0, "{stderr}");
    assert_nothing_left(domain);
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    (read_json(&out.join("summary.json")), events + &stderr)
}

/// Lockstep (its watchdog trips only after `lockstep-timeout` without an answer, so no
/// timing decides which group is stopped), long enough that the run is still on when the
/// failed group's restart comes: it ends when every robot has parked, that group's after its
/// restart.
const LONG_LOCKSTEP: [&str; 4] = [
    "--set",
    "scenario.duration=3600",
    "--set",
    "timing.lockstep-timeout=1",
];

#[test]
fn a_crash_in_one_group_stops_and_restarts_only_that_group() {
    let dir = scratch("groups-crash");
    let groups = two_groups(Some(&fixture_command()));
    let scenario = with_groups(&dir, "crash.toml", "tests/park-small.toml", &groups);
    let out = dir.join("run");
    let (child, domain) = start_run_with_env(
        &scenario,
        &out,
        &LONG_LOCKSTEP,
        &[("FLEET_FIXTURE", "crash-after:40@b")],
    );
    let (s, events) = finish(child, &domain, &out);
    assert_eq!(s["all_done"], true, "{s:#}");
    let (a, b) = (group(&s, "a"), group(&s, "b"));
    assert_eq!(b["restarts"], 1, "{s:#}");
    assert_eq!(a["restarts"], 0, "{s:#}");
    assert!(b["watchdog_stops"].as_u64().unwrap() >= 1, "{s:#}");
    assert_eq!(
        a["watchdog_stops"], 0,
        "only b's robots were stopped: {s:#}"
    );
    assert_eq!(a["epochs"], serde_json::json!([1]), "a never changed hands");
    assert_eq!(s["controller_restarts"], 1);
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"controller-restarted\"") && l.contains("\"group\":\"b\"")),
        "{events}"
    );
}

#[test]
fn a_restart_that_fails_before_it_takes_over_leaves_its_group_detached() {
    // b's first controller crashes, its restart (epoch 3) fails at start, the next (4)
    // drives. The sim was never switched to epoch 3: the Detach after its failure must still
    // detach b (and end the lockstep wait for 3), or every group waits for a dead standby
    // for the startup timeout, then for b's dead epoch 2 a lockstep-timeout per tick.
    let dir = scratch("groups-failed-restart");
    let groups = two_groups(Some(&fixture_command()));
    let scenario = with_groups(&dir, "fail.toml", "tests/park-small.toml", &groups);
    let out = dir.join("run");
    let (child, domain) = start_run_with_env(
        &scenario,
        &out,
        &LONG_LOCKSTEP,
        &[("FLEET_FIXTURE", "crash-then-fail:40@b")],
    );
    let (s, events) = finish(child, &domain, &out);
    assert_eq!(s["all_done"], true, "{s:#}");
    let (a, b) = (group(&s, "a"), group(&s, "b"));
    assert_eq!(b["restarts"], 2, "{s:#}");
    assert_eq!(
        b["epochs"],
        serde_json::json!([2, 4]),
        "3 never took over: {s:#}"
    );
    assert_eq!(
        (a["restarts"].as_u64(), a["watchdog_stops"].as_u64()),
        (Some(0), Some(0))
    );
    assert!(
        events
            .lines()
            .any(|l| l.contains("\"swap-failed\"") && l.contains("\"epoch\":3")),
        "{events}"
    );
    let sim_log = std::fs::read_to_string(out.join("sim.log")).unwrap();
    assert_eq!(
        sim_log.matches("group detached").count(),
        2,
        "b detached after each failure: {sim_log}"
    );
    assert!(
        !sim_log.contains("standby controller never answered"),
        "nobody waited for the dead standby: {sim_log}"
    );
}

#[test]
fn a_hang_in_one_group_in_lockstep_detaches_it_and_the_others_drive_on() {
    let dir = scratch("groups-hang");
    let groups = two_groups(Some(&fixture_command()));
    let scenario = with_groups(&dir, "hang.toml", "tests/park-small.toml", &groups);
    let out = dir.join("run");
    let (child, domain) = start_run_with_env(
        &scenario,
        &out,
        &LONG_LOCKSTEP,
        &[("FLEET_FIXTURE", "hang-after:40@b")],
    );
    let (s, events) = finish(child, &domain, &out);
    assert_eq!(s["all_done"], true, "{s:#}");
    let (a, b) = (group(&s, "a"), group(&s, "b"));
    assert_eq!(b["restarts"], 1, "{s:#}");
    assert_eq!(a["restarts"], 0, "{s:#}");
    assert_eq!(a["watchdog_stops"], 0, "{s:#}");
    assert!(events.contains("stopped answering"), "{events}");
    let sim_log = std::fs::read_to_string(out.join("sim.log")).unwrap();
    assert!(
        sim_log.contains("detached"),
        "b was detached meanwhile: {sim_log}"
    );
}

#[test]
fn a_stalled_group_in_realtime_misses_deadlines_and_the_other_drives_on() {
    let dir = scratch("groups-misses");
    let groups = two_groups(Some(&fixture_command()));
    let scenario = with_groups(&dir, "stall.toml", "tests/restart-realtime.toml", &groups);
    let out = dir.join("run");
    // A period of 100 ms and a watchdog of 1 s: the stalled group misses every tick until it
    // is detached (killed as hung); the one that answers keeps a second of slack before its
    // watchdog, though on a loaded machine it may miss a tick now and then, so its misses are
    // not asserted.
    let (child, domain) = start_run_with_env(
        &scenario,
        &out,
        &[
            "--set",
            "timing.control-hz=10",
            "--set",
            "timing.command-timeout=1",
        ],
        &[("FLEET_FIXTURE", "hang-after:40@b")],
    );
    let (s, _) = finish(child, &domain, &out);
    let (a, b) = (group(&s, "a"), group(&s, "b"));
    let misses = |g: &serde_json::Value| g["deadline_misses"].as_u64().unwrap();
    assert!(misses(b) > 0, "{s:#}");
    assert_eq!(
        s["deadline_misses"].as_u64().unwrap(),
        misses(a) + misses(b),
        "the total is the sum: {s:#}"
    );
    assert_eq!(b["restarts"], 1, "{s:#}");
    // a drove on: every robot of it done, never stopped by its watchdog.
    assert_eq!(
        a["tasks_done"].as_u64(),
        Some(a["robots"].as_array().unwrap().len() as u64),
        "{s:#}"
    );
    assert_eq!(a["watchdog_stops"], 0, "{s:#}");
}

fn fleet_cmd(args: &[&str]) -> std::process::Output {
    let mut cmd = Command::new(bin("fleet"));
    cmd.args(args);
    run_with_watchdog(cmd, Duration::from_secs(90))
}

#[test]
fn fleet_swap_and_list_speak_of_groups() {
    let dir = scratch("groups-cli");
    let groups = "[[controllers]]\nname = \"a\"\nrobots = [\"0-3\"]\n\n\
                  [[controllers]]\nname = \"b\"\nrobots = \"rest\"\n";
    let scenario = with_groups(&dir, "cli.toml", "tests/long-realtime.toml", groups);
    let out = dir.join("run");
    let (child, domain) = start_run(&scenario, &out, &[]);

    let listed = fleet_cmd(&["list"]);
    let list = text(&listed.stdout);
    assert!(list.contains(&domain), "{list}");
    assert!(
        list.lines()
            .any(|l| l.contains("group a") && l.contains("0-3") && l.contains("builtin")),
        "{list}"
    );
    assert!(
        list.lines()
            .any(|l| l.contains("group b") && l.contains("4-7")),
        "{list}"
    );

    // Without --group on a two-group run: bad input naming the groups, nothing started.
    let which = fleet_cmd(&["swap", &domain, "--set", "controller.parking.k1=0.8"]);
    assert_eq!(code(which.status), 2, "{}", text(&which.stderr));
    assert!(
        text(&which.stderr).contains("a, b"),
        "{}",
        text(&which.stderr)
    );
    let unknown = fleet_cmd(&["swap", &domain, "--group", "c"]);
    assert_eq!(code(unknown.status), 2, "{}", text(&unknown.stderr));
    assert!(
        text(&unknown.stderr).contains("no such group"),
        "{}",
        text(&unknown.stderr)
    );

    let ok = fleet_cmd(&[
        "swap",
        &domain,
        "--group",
        "b",
        "--set",
        "controller.parking.k1=0.8",
    ]);
    assert_eq!(
        code(ok.status),
        0,
        "{}{}",
        text(&ok.stdout),
        text(&ok.stderr)
    );
    assert!(
        text(&ok.stdout).contains("epoch 3 is in charge of group b"),
        "{}",
        text(&ok.stdout)
    );
    wait_until(
        Duration::from_secs(10),
        "the registry to show b at epoch 3",
        || {
            record_of(&out)
                .is_some_and(|r| r["groups"][1]["epoch"] == 3 && r["groups"][0]["epoch"] == 1)
        },
    );
    // The new epoch's own scenario has the swap's setting.
    let frozen = std::fs::read_to_string(out.join("scenario-e3.toml")).unwrap();
    assert!(frozen.contains("k1 = 0.8"), "{frozen}");

    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&out.join("summary.json"));
    assert_eq!(group(&s, "a")["epochs"], serde_json::json!([1]), "{s:#}");
    assert_eq!(group(&s, "b")["epochs"], serde_json::json!([2, 3]), "{s:#}");
    assert_eq!(s["swaps"][0]["group"], "b");
    assert_eq!(s["swaps"][0]["missed_ticks"], 0, "{s:#}");
    // The report's table has a row per group.
    let report = text(&output.stdout);
    assert!(
        report
            .lines()
            .any(|l| l.trim_start().starts_with("a ") && l.contains("0-3")),
        "{report}"
    );
    assert!(
        report
            .lines()
            .any(|l| l.trim_start().starts_with("b ") && l.contains("2,3")),
        "{report}"
    );
}

#[test]
fn a_groups_settings_are_its_first_epochs_own_frozen_scenario() {
    let dir = scratch("groups-settings");
    let groups = "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\n\n\
                  [[controllers]]\nname = \"b\"\nrobots = [0]\n\
                  settings = { \"controller.parking.k1\" = 0.8 }\n";
    let scenario = with_groups(&dir, "settings.toml", "tests/park-small.toml", groups);
    let s = run_ok(&dir, "run", &scenario, &[]);
    assert_eq!(s["all_done"], true, "{s:#}");
    let out = dir.join("run");
    // a has no settings: the run's scenario; b's first epoch (2) has its own.
    assert!(!out.join("scenario-e1.toml").exists());
    let frozen = std::fs::read_to_string(out.join("scenario-e2.toml")).unwrap();
    let overrides = fleet_protocol::scenario::Overrides::default();
    let e2 = fleet_protocol::scenario::parse(&frozen, "scenario-e2.toml", "x", &overrides).unwrap();
    assert_eq!(e2.parking.k1, 0.8, "{frozen}");
    let log = std::fs::read_to_string(out.join("controller-e2.log")).unwrap();
    assert!(log.contains("group=b"), "{log}");
}

#[test]
fn a_group_out_of_restarts_fails_the_run_naming_it() {
    let dir = scratch("groups-no-restart");
    let groups = format!(
        "{}\n[supervision]\nmax-restarts = 0\n",
        two_groups(Some(&fixture_command()))
    );
    let scenario = with_groups(&dir, "crash.toml", "tests/restart-realtime.toml", &groups);
    let out = dir.join("run");
    let (child, domain) = start_with_fixture(&scenario, &out, "crash-after:40@b");
    let output = wait_with_watchdog(child, Duration::from_secs(120));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert_nothing_left(&domain);
    assert!(
        stderr.contains("group \"b\""),
        "the error names the group: {stderr}"
    );
    let s = read_json(&out.join("summary.json"));
    assert_eq!(group(&s, "b")["restarts"], 0, "{s:#}");
}

#[test]
fn controller_flags_are_refused_beside_controller_groups() {
    let dir = scratch("groups-flags");
    let scenario = with_groups(&dir, "g.toml", "tests/park-small.toml", &two_groups(None));
    for flag in [
        &["--controller", "builtin"][..],
        &[
            "--controller-bin",
            bin("fixture-controller").to_str().unwrap(),
        ][..],
    ] {
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(&scenario)
            .arg("--out")
            .arg(dir.join("run"))
            .args(flag);
        let output = run_with_watchdog(cmd, Duration::from_secs(60));
        let stderr = text(&output.stderr);
        assert_eq!(code(output.status), 2, "{flag:?}: {stderr}");
        assert!(
            stderr.contains("[[controllers]]") && stderr.contains("a, b"),
            "{flag:?}: {stderr}"
        );
        assert!(
            stderr.contains("each group names its own program (`command` in its"),
            "{flag:?}: {stderr}"
        );
        assert!(!dir.join("run").exists(), "nothing started");
    }
}

/// The `--group` of process `pid`'s command line, if it has one.
fn group_arg(pid: u32) -> Option<String> {
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).ok()?;
    let args: Vec<String> = cmdline
        .split(|b| *b == 0)
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect();
    let i = args.iter().position(|a| a == "--group")?;
    args.get(i + 1).cloned()
}

/// `Cpus_allowed_list` of process `pid`.
fn cpus_of(pid: u32) -> String {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let line = status
        .lines()
        .find(|l| l.starts_with("Cpus_allowed_list:"))
        .unwrap();
    line.split(':').nth(1).unwrap().trim().to_owned()
}

#[test]
fn pin_spread_puts_each_groups_controller_on_its_own_core() {
    let ncpu = std::thread::available_parallelism().unwrap().get();
    let dir = scratch("groups-spread");
    let groups = "[[controllers]]\nname = \"a\"\nrobots = [\"0-3\"]\n\n\
                  [[controllers]]\nname = \"b\"\nrobots = \"rest\"\n";
    let scenario = with_groups(&dir, "spread.toml", "tests/long-realtime.toml", groups);
    let out = dir.join("run");
    let (child, domain) = start_run(&scenario, &out, &["--pin", "spread"]);
    let mut seen = std::collections::BTreeMap::new();
    wait_until(Duration::from_secs(10), "both groups' controllers", || {
        for pid in processes_of(&domain) {
            if let Some(g) = group_arg(pid) {
                seen.insert(g, cpus_of(pid));
            }
        }
        seen.len() == 2
    });
    let sim = cpus_of(child_pid(&domain, "fleet-sim"));
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    // Group i on core (i + 1) % ncpu; the sim (read before the end) on core 0.
    assert_eq!(seen["a"], (1 % ncpu).to_string(), "{seen:?}");
    assert_eq!(seen["b"], (2 % ncpu).to_string(), "{seen:?}");
    assert_eq!(sim, "0");
}
