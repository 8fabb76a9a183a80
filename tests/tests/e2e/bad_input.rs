//! Bad input exits 2 with a message naming the problem, and starts nothing.

use std::time::Duration;

use fleet_tests::*;

/// Runs `fleet run` on a bad input and checks: exit 2, the message names `needle`, no run
/// was started (no run id printed, no output folder).
fn refused(args: &[&str], needle: &str) {
    let dir = scratch("bad-input");
    let out = dir.join("never");
    let mut cmd = fleet();
    cmd.arg("run").args(args).arg("--out").arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 2, "{args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: message should name '{needle}': {stderr}"
    );
    assert!(
        !text(&output.stdout).contains("fleet: run "),
        "a run was started"
    );
    assert!(!out.exists(), "an output folder was created");
}

#[test]
fn scenario_errors_name_the_key_or_the_line() {
    let c = |name: &str| config(name).display().to_string();
    refused(
        &[&c("tests/bad-overlapping-starts.toml")],
        "robots[1].start",
    );
    refused(
        &[&c("tests/bad-goal-in-obstacle.toml")],
        "world.obstacles[0]",
    );
    refused(&[&c("tests/bad-syntax.toml")], "line 4");
    refused(
        &[&c("tests/bad-reference-leaves-arena.toml")],
        "robot 2: cannot build its reference: the trajectory leaves the arena",
    );
    refused(
        &["/nonexistent/scenario.toml"],
        "/nonexistent/scenario.toml",
    );
    refused(&[&c("tests/park-small.toml"), "--robots", "2"], "--robots");
}

#[test]
fn unknown_keys_and_non_finite_numbers_are_refused() {
    let dir = scratch("bad-keys");
    let base = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let typo = write_scenario(
        &dir,
        "typo.toml",
        &base.replace("[world]", "[world]\nfricton = 0.5"),
    );
    refused(&[&typo.display().to_string()], "fricton");
    let nan = write_scenario(
        &dir,
        "nan.toml",
        &base.replace("duration = 30.0", "duration = nan"),
    );
    refused(&[&nan.display().to_string()], "scenario.duration");
    let rates = write_scenario(
        &dir,
        "rates.toml",
        &base.replace("[world]", "[timing]\ncontrol-hz = 70\n[world]"),
    );
    refused(&[&rates.display().to_string()], "timing.control-hz");
}

#[test]
fn bad_flags_exit_2() {
    refused(&["--mode", "sideways"], "sideways");
    refused(&["--robots", "many"], "many");
    refused(&["--startup-timeout=-1"], "startup-timeout");
}

#[test]
fn a_controller_program_that_cannot_be_executed_is_refused_before_anything_starts() {
    let dir = scratch("not-executable");
    let program = write_scenario(&dir, "controller.sh", "#!/bin/sh\nexit 0\n");
    let scenario = config("tests/park-small.toml");
    let args = [
        scenario.to_str().unwrap(),
        "--controller-bin",
        program.to_str().unwrap(),
    ];
    refused(&args, "not executable");
}

#[test]
fn a_bad_reference_is_refused_whatever_the_controller_program() {
    // The manager checks references itself (fleet_protocol::reference), not through the
    // controller it would start: another program changes nothing.
    let dir = scratch("bad-reference-program");
    let program = write_scenario(&dir, "controller.sh", "#!/bin/sh\nexit 0\n");
    std::fs::set_permissions(
        &program,
        std::os::unix::fs::PermissionsExt::from_mode(0o755),
    )
    .unwrap();
    let scenario = config("tests/bad-reference-leaves-arena.toml");
    let needle = "robot 2: cannot build its reference: the trajectory leaves the arena";
    let args = [
        scenario.to_str().unwrap(),
        "--controller-bin",
        program.to_str().unwrap(),
    ];
    refused(&args, needle);
    let mut cmd = fleet();
    cmd.arg("check").arg(&scenario);
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 2, "{stderr}");
    assert!(stderr.contains(needle), "{stderr}");
}

#[test]
fn check_prints_the_resolved_scenario_or_the_error() {
    let mut cmd = fleet();
    cmd.args(["check"]).arg(config("demo.toml"));
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert!(stdout.contains("robots     36"), "{stdout}");
    assert!(stdout.contains("physics 200 Hz, control 50 Hz"), "{stdout}");

    let mut cmd = fleet();
    cmd.args(["check"])
        .arg(config("tests/bad-goal-in-obstacle.toml"));
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    assert_eq!(code(output.status), 2);
    assert!(text(&output.stderr).contains("robots[0].park"));
}

#[test]
fn check_prints_the_controller_groups() {
    let mut cmd = fleet();
    cmd.args(["check"]).arg(config("groups.toml"));
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert!(stdout.contains("  groups     2\n"), "{stdout}");
    assert!(
        stdout.contains(
            "    baseline  robots 6-35 (30), program builtin, host local, avoidance off\n"
        ),
        "{stdout}"
    );
    assert!(
        stdout.contains(
            "    brisk     robots 0-5 (6), program builtin, host local, avoidance off, \
             settings controller.parking.k1=0.8 controller.parking.k2=1.6\n"
        ),
        "{stdout}"
    );

    let mut cmd = fleet();
    cmd.args(["check"]).arg(config("groups-remote.toml"));
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert!(
        stdout.contains("away  robots 0-3 (4), program the one `fleet join` runs, host remote"),
        "{stdout}"
    );

    // Without [[controllers]]: one group, "fleet", with every robot.
    let mut cmd = fleet();
    cmd.args(["check"]).arg(config("demo.toml"));
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("  groups     1 (no [[controllers]]: one group with every robot)\n"),
        "{stdout}"
    );
    assert!(
        stdout.contains("    fleet  robots 0-35 (36), program builtin"),
        "{stdout}"
    );
}

#[test]
fn bad_controller_groups_are_refused_naming_the_group() {
    let dir = scratch("bad-groups");
    let base = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let cases = [
        (
            "overlap.toml",
            "[[controllers]]\nname = \"a\"\nrobots = [0, 1]\n\
             [[controllers]]\nname = \"b\"\nrobots = [\"1-3\"]\n",
            "controllers[1] (\"b\").robots`: robot 1 is already in controllers[0] (\"a\")",
        ),
        (
            "unclaimed.toml",
            "[[controllers]]\nname = \"a\"\nrobots = [0, 1]\n",
            "robots 2-3 belong to no group",
        ),
        (
            "unknown.toml",
            "[[controllers]]\nname = \"a\"\nrobots = [0, 9]\n\
             [[controllers]]\nname = \"b\"\nrobots = \"rest\"\n",
            "controllers[0] (\"a\").robots`: robot 9 is not in the fleet",
        ),
        (
            "run-command.toml",
            "[controller]\ncommand = \"builtin\"\n\
             [[controllers]]\nname = \"a\"\nrobots = \"rest\"\n",
            "`controller.command`: with [[controllers]]",
        ),
        (
            "swap-group.toml",
            "[[controllers]]\nname = \"a\"\nrobots = [0]\n\
             [[controllers]]\nname = \"b\"\nrobots = \"rest\"\n\
             [[events]]\nat = 1.0\nswap-controller = { set = {} }\n",
            "`events[0].swap-controller.group`: the run has several controller groups",
        ),
    ];
    for (name, groups, needle) in cases {
        let file = write_scenario(&dir, name, &format!("{base}\n{groups}"));
        refused(&[&file.display().to_string()], needle);
    }
}
