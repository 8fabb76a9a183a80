//! Every duration, count and rate is range-checked where it is read: exit 2 naming the key or
//! the flag and the allowed range, never a panic (1e300 seconds used to panic in
//! `Duration::from_secs_f64`, exit 101, one of them leaking the run's shared memory).

use std::time::Duration;

use fleet_tests::*;

/// Runs `cmd`, expects exit 2 with `needles` in its error output, and no run started.
fn refused(mut cmd: std::process::Command, needles: &[&str]) {
    cmd.stdin(std::process::Stdio::null());
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 2, "{needles:?}: {stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "should name '{needle}': {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !text(&output.stdout).contains("fleet: run "),
        "a run was started"
    );
}

/// `fleet run` on park-small with `section`'s key set to `value`, into a scratch folder.
fn run_with(section: &str, line: &str) -> std::process::Command {
    let dir = scratch("ranges");
    let base = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let text = if section == "scenario" {
        base.replace("duration = 30.0", line)
    } else {
        format!("{base}\n[{section}]\n{line}\n")
    };
    let file = write_scenario(&dir, "s.toml", &text);
    let mut cmd = fleet();
    cmd.arg("run").arg(file).arg("--out").arg(dir.join("never"));
    cmd
}

#[test]
fn huge_and_absurd_scenario_values_are_refused_with_their_range() {
    let day = "(0, 86400] (one day)";
    for (section, line, key, range) in [
        (
            "timing",
            "lockstep-timeout = 1e300",
            "timing.lockstep-timeout",
            day,
        ),
        (
            "timing",
            "command-timeout = 1e300",
            "timing.command-timeout",
            day,
        ),
        (
            "supervision",
            "backoff = 1e300",
            "supervision.backoff",
            "[0, 3600]",
        ),
        (
            "supervision",
            "max-restarts = 4000000000",
            "supervision.max-restarts",
            "[0, 1000]",
        ),
        (
            "timing",
            "physics-hz = 4000000000",
            "timing.physics-hz",
            "[1, 10000]",
        ),
        ("scenario", "duration = 1e300", "scenario.duration", day),
    ] {
        refused(run_with(section, line), &[key, range]);
    }
    let dir = scratch("ranges-event");
    let base = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let event = "[[events]]\nat = 1e300\nswap-controller = { set = {} }\n";
    let file = write_scenario(&dir, "s.toml", &format!("{base}\n{event}"));
    let mut cmd = fleet();
    cmd.arg("check").arg(file);
    refused(cmd, &["events[0].at", "[0, 86400]"]);
}

#[test]
fn huge_flag_values_are_refused_with_their_range() {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .args(["--startup-timeout", "1e300"]);
    refused(cmd, &["--startup-timeout", "(0, 86400]"]);

    let mut cmd = fleet();
    cmd.args(["stress", "--seconds", "1e300", "--robots", "10"]);
    refused(cmd, &["--seconds", "(0, 86400]"]);

    let domain = format!("ranges-{}", std::process::id());
    let mut cmd = std::process::Command::new(bin("fleet-sim"));
    cmd.arg("--scenario")
        .arg(config("tests/park-small.toml"))
        .args(["--domain", &domain, "--startup-timeout", "1e300"]);
    refused(cmd, &["--startup-timeout", "(0, 86400]"]);
    for program in ["fleet-sim", "fleet-controller"] {
        let mut cmd = std::process::Command::new(bin(program));
        cmd.arg("--scenario")
            .arg(config("tests/park-small.toml"))
            .args(["--domain", &domain, "--epoch", "0"]);
        refused(cmd, &["--epoch", "0"]);
    }
    assert_nothing_left(&domain);
}

#[test]
fn a_reference_too_long_to_hold_is_refused_not_allocated() {
    // A path at 1e-9 m/s, or 1e-300, asked for gigabytes of reference samples (abort, panic).
    let dir = scratch("ranges-reference");
    let base = std::fs::read_to_string(config("course.toml")).unwrap();
    let start = base
        .find("trajectory = {")
        .expect("course.toml has a trajectory");
    let end = start + base[start..].find('\n').unwrap();
    for speed in ["1e-9", "1e-300"] {
        let task = format!("path = {{ waypoints = [[3.0, 0.0]], speed = {speed} }}");
        let text = format!("{}{task}{}", &base[..start], &base[end..]);
        let file = write_scenario(&dir, "slow.toml", &text);
        let mut cmd = fleet();
        cmd.arg("check").arg(file);
        refused(cmd, &["robot 0", "more than 250000 samples"]);
    }
}

/// `[sensors]` is declared but not simulated yet: turned on, `fleet run` refuses it (exit 2,
/// naming the key, before anything starts). `[noise]` is simulated: out of range, the range is
/// named; on, `fleet check` accepts it and says which keys are on.
#[test]
fn sensors_turned_on_are_refused_noise_out_of_range_too() {
    let not_simulated = "not simulated in this release";
    for (section, line, key, says) in [
        (
            "noise",
            "position-sd = -0.02",
            "noise.position-sd",
            "[0, 10]",
        ),
        (
            "noise",
            "latency-ticks = 5000",
            "noise.latency-ticks",
            "1000",
        ),
        (
            "noise",
            "drop-probability = 2.0",
            "noise.drop-probability",
            "[0, 1]",
        ),
        (
            "sensors.lidar",
            "beams = 32",
            "sensors.lidar.beams",
            not_simulated,
        ),
        (
            "sensors.lidar",
            "rate-hz = 7",
            "sensors.lidar.rate-hz",
            "does not divide",
        ),
        (
            "sensors.neighbours",
            "radius = 2.0",
            "sensors.neighbours.radius",
            not_simulated,
        ),
        (
            "sensors.contact",
            "enabled = true",
            "sensors.contact.enabled",
            not_simulated,
        ),
    ] {
        refused(run_with(section, line), &[key, says]);
    }
    // Off, they are accepted and described as given.
    let dir = scratch("ranges-off");
    let base = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let off = "[noise]\nposition-sd = 0.0\n[sensors.contact]\nenabled = false\n";
    let file = write_scenario(&dir, "off.toml", &format!("{base}\n{off}"));
    let mut check = fleet();
    check.arg("check").arg(file).arg("--json");
    let output = run_with_watchdog(check, Duration::from_secs(30));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["scenario"]["noise"]["position-sd"], 0.0);
    assert_eq!(json["scenario"]["sensors"]["contact"]["enabled"], false);
    // On, noise is accepted, and `fleet check` names the keys that are on.
    let on = "[noise]\nposition-sd = 0.02\nlatency-ticks = 2\n";
    let file = write_scenario(&dir, "on.toml", &format!("{base}\n{on}"));
    let mut check = fleet();
    check.arg("check").arg(file);
    let output = run_with_watchdog(check, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert!(
        stdout.contains("noise      position-sd = 0.02, latency-ticks = 2"),
        "{stdout}"
    );
}
