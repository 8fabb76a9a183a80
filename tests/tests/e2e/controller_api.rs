//! The controller API through the real binaries: the built-in controller started by hand
//! with nothing but the run's domain takes the fleet from the sim's description; the example
//! controller of `examples/rust` (the trait and `api::run`, nothing else) parks the demo fleet
//! under `fleet run`, judged by the referee; the standard arguments come from the
//! environment too.

use std::process::{Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

/// `fleet-sim --scenario configs/demo.toml --domain D --out DIR` in the background.
fn sim(domain: &str, out: &std::path::Path) -> std::process::Child {
    use std::os::unix::process::CommandExt;
    Command::new(bin("fleet-sim"))
        .arg("--scenario")
        .arg(config("demo.toml"))
        .args(["--domain", domain])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap()
}

/// Runs `controller` beside a sim of the demo and checks that both end cleanly, every robot
/// done by the referee's verdict, nothing left.
fn parks_the_demo_by_hand(test: &str, controller: impl FnOnce(&str) -> Command) {
    let dir = scratch(test);
    let domain = format!("{test}-{}", std::process::id());
    let sim = sim(&domain, &dir.join("out"));
    let ctl = run_with_watchdog(controller(&domain), Duration::from_secs(120));
    let sim = wait_with_watchdog(sim, Duration::from_secs(120));
    assert_eq!(code(sim.status), 0, "{}", text(&sim.stderr));
    assert_eq!(code(ctl.status), 0, "{}", text(&ctl.stderr));
    let s = read_json(&dir.join("out/summary.json"));
    assert_eq!(s["all_done"], true, "{s:#}");
    assert_eq!(s["robots"], 36, "{s:#}");
    assert_nothing_left(&domain);
}

#[test]
fn the_builtin_controller_by_hand_takes_the_fleet_from_the_wire() {
    // No --scenario: the fleet and the settings come from the sim's description.
    parks_the_demo_by_hand("by-hand-wire", |domain| {
        let mut ctl = Command::new(bin("fleet-controller"));
        ctl.args(["--domain", domain]);
        ctl
    });
}

#[test]
fn a_controller_takes_its_standard_arguments_from_the_environment() {
    parks_the_demo_by_hand("by-hand-env", |domain| {
        let mut ctl = Command::new(bin("example-controller"));
        ctl.env("FLEET_DOMAIN", domain).env("FLEET_EPOCH", "1");
        ctl
    });
}

#[test]
fn the_example_controller_parks_the_demo_fleet_under_fleet_run() {
    let dir = scratch("example-controller");
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("demo.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--controller-bin")
        .arg(bin("example-controller"));
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["all_done"], true, "{s:#}");
    let robots = s["per_robot"].as_array().unwrap();
    assert_eq!(robots.len(), 36);
    assert!(
        robots.iter().all(|r| r["done"] == true),
        "every task done by the referee: {s:#}"
    );
}

#[test]
fn fleet_controller_help_says_what_it_is_now() {
    let out = run_with_watchdog(
        {
            let mut c = Command::new(bin("fleet-controller"));
            c.arg("--help");
            c
        },
        Duration::from_secs(20),
    );
    assert_eq!(code(out.status), 0);
    let help = text(&out.stdout);
    for word in [
        "parking",
        "trajectories",
        "paths",
        "fleet run",
        "--domain",
        "--scenario",
        "FLEET_DOMAIN",
    ] {
        assert!(help.contains(word), "--help lacks {word}: {help}");
    }
    assert!(!help.contains("runs the parking law for"), "{help}");
}
