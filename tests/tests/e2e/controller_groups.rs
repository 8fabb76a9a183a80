//! Controller groups from the controllers' side, through the real binaries started by hand
//! beside `fleet-sim` (no manager): each group's controller drives only its group's robots —
//! the built-in controller for one group, the example controller of `examples/rust` for the
//! other — and every robot parks; a controller that does not say which group it drives, or
//! names one the fleet does not have, is refused (exit 2) naming the groups.

use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

/// `fleet-sim --scenario configs/groups.toml` (groups "baseline", robots 6-35, and "brisk",
/// robots 0-5, with higher parking gains) in the background.
fn sim(domain: &str, out: &std::path::Path) -> std::process::Child {
    Command::new(bin("fleet-sim"))
        .arg("--scenario")
        .arg(config("groups.toml"))
        .args(["--domain", domain, "--startup-timeout", "60"])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap()
}

fn controller(program: &str, domain: &str, args: &[&str]) -> Command {
    let mut c = Command::new(bin(program));
    c.args(["--domain", domain])
        .args(args)
        .env_remove("FLEET_GROUP");
    c.process_group(0);
    c
}

#[test]
fn each_group_drives_its_own_robots_and_a_controller_without_its_group_is_refused() {
    let dir = scratch("controller-groups");
    let domain = format!("controller-groups-{}", std::process::id());
    let sim = sim(&domain, &dir.join("out"));
    let limit = Duration::from_secs(60);
    let none = run_with_watchdog(controller("fleet-controller", &domain, &[]), limit);
    assert_eq!(code(none.status), 2, "{}", text(&none.stderr));
    assert!(
        text(&none.stderr).contains("the fleet has 2 controller groups (baseline, brisk)"),
        "{}",
        text(&none.stderr)
    );
    let unknown = run_with_watchdog(
        controller("example-controller", &domain, &["--group", "nosuch"]),
        limit,
    );
    assert_eq!(code(unknown.status), 2, "{}", text(&unknown.stderr));
    assert!(
        text(&unknown.stderr).contains(
            "--group nosuch: the fleet has no such controller group (its groups: \
                       baseline, brisk)"
        ),
        "{}",
        text(&unknown.stderr)
    );
    // Group g's first epoch is g + 1; the group comes from FLEET_GROUP as from --group.
    let mut baseline = controller("fleet-controller", &domain, &["--epoch", "1"]);
    baseline.env("FLEET_GROUP", "baseline");
    let baseline = baseline.stderr(Stdio::piped()).spawn().unwrap();
    let brisk = controller(
        "example-controller",
        &domain,
        &["--group", "brisk", "--epoch", "2"],
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let sim = wait_with_watchdog(sim, Duration::from_secs(120));
    let baseline = wait_with_watchdog(baseline, limit);
    let brisk = wait_with_watchdog(brisk, limit);
    assert_eq!(code(sim.status), 0, "{}", text(&sim.stderr));
    assert_eq!(code(baseline.status), 0, "{}", text(&baseline.stderr));
    assert_eq!(code(brisk.status), 0, "{}", text(&brisk.stderr));
    assert!(
        text(&brisk.stderr).contains("group=brisk robots=6 fleet=36"),
        "{}",
        text(&brisk.stderr)
    );
    assert_nothing_left(&domain);
    let s = read_json(&dir.join("out/summary.json"));
    assert_eq!(s["all_done"], true, "{s:#}");
    let groups = s["groups"].as_array().unwrap();
    let brisk = groups.iter().find(|g| g["name"] == "brisk").unwrap();
    assert_eq!(
        brisk["robots"],
        serde_json::json!([0, 1, 2, 3, 4, 5]),
        "{s:#}"
    );
    assert_eq!(
        (&brisk["tasks_done"], &brisk["watchdog_stops"]),
        (&6.into(), &0.into())
    );
    let baseline = groups.iter().find(|g| g["name"] == "baseline").unwrap();
    assert_eq!(baseline["tasks_done"], 30, "{s:#}");
}
