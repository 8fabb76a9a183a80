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

/// configs/obstacles.toml (a flatness path, a pure-pursuit path and a trajectory: tracker
/// state to hand over) in two controller groups, with `events` appended.
fn obstacles_in_groups(dir: &std::path::Path, name: &str, events: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(config("obstacles.toml")).unwrap()
        + "\n[[controllers]]\nname = \"flat\"\nrobots = [0, 2]\n\
           \n[[controllers]]\nname = \"pursuit\"\nrobots = \"rest\"\n"
        + events;
    write_scenario(dir, name, &text)
}

fn run_lockstep(scenario: &std::path::Path, out: &std::path::Path) -> serde_json::Value {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .arg("--no-plot");
    run_to_success(
        cmd,
        &scenario.display().to_string(),
        Duration::from_secs(180),
    );
    read_json(&out.join("summary.json"))
}

/// Each group's live swap (identical settings) hands over on that group's own handover
/// service, with that group's robots only: the tracker states go across, and the lockstep
/// run is byte-identical to the one without swaps.
#[test]
fn an_identical_swap_of_each_group_hands_over_per_group_and_changes_nothing() {
    let dir = scratch("controller-groups-swap");
    let plain = obstacles_in_groups(&dir, "plain.toml", "");
    let swapped = obstacles_in_groups(
        &dir,
        "swapped.toml",
        "\n[[events]]\nat = 10.0\nswap-controller = { group = \"pursuit\", set = {} }\n\
         \n[[events]]\nat = 12.0\nswap-controller = { group = \"flat\", set = {} }\n",
    );
    run_lockstep(&plain, &dir.join("plain"));
    let s = run_lockstep(&swapped, &dir.join("swapped"));
    let swaps = s["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 2, "{s:#}");
    assert!(swaps.iter().all(|w| w["missed_ticks"] == 0), "{swaps:?}");
    // Group 0 ("flat") starts under epoch 1, group 1 ("pursuit") under 2; the swaps take 3
    // and 4, each taking over its own group's state.
    let mut took_over = Vec::new();
    for log in ["controller-e3.log", "controller-e4.log"] {
        let log = std::fs::read_to_string(dir.join("swapped").join(log)).unwrap();
        let from = ["from=1", "from=2"].into_iter().find(|f| log.contains(f));
        let group = ["group=flat", "group=pursuit"]
            .into_iter()
            .find(|g| log.contains(g));
        assert!(log.contains("took over the handed-over state"), "{log}");
        took_over.push((group, from));
    }
    took_over.sort();
    assert_eq!(
        took_over,
        [
            (Some("group=flat"), Some("from=1")),
            (Some("group=pursuit"), Some("from=2"))
        ]
    );
    let a = std::fs::read(dir.join("plain/trajectories.csv")).unwrap();
    let b = std::fs::read(dir.join("swapped/trajectories.csv")).unwrap();
    assert!(
        a == b,
        "a group's swap changed the trajectories: its handover was not exact"
    );
}

/// Head-on, 10 cm off each other's line: robot 0's group runs avoidance (its own
/// `settings`), robot 1's does not. Robot 1 does not yield (it drives its line exactly); robot
/// 0, for which robot 1 is a non-cooperative neighbour, gets out of its way: no collision.
#[test]
fn a_group_with_avoidance_keeps_clear_of_a_group_without_it_which_does_not_yield() {
    let dir = scratch("controller-groups-avoidance");
    let scenario = write_scenario(
        &dir,
        "head-on.toml",
        "[scenario]\nname = \"head-on\"\nduration = 60.0\n[world]\nsize = [20.0, 10.0]\n\
         [[robots]]\nstart = [-6.0, 0.05, 0.0]\npark = [6.0, 0.05, 0.0]\n\
         [[robots]]\nstart = [6.0, -0.05, 3.14159]\npark = [-6.0, -0.05, 3.14159]\n\
         [[controllers]]\nname = \"careful\"\nrobots = [0]\n\
         settings = { \"controller.avoidance.enabled\" = true }\n\
         [[controllers]]\nname = \"careless\"\nrobots = [1]\n",
    );
    let out = dir.join("run");
    let s = run_lockstep(&scenario, &out);
    assert_eq!(
        (&s["all_done"], &s["collisions"]),
        (&true.into(), &0.into()),
        "{s:#}"
    );
    let csv = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let (mut straight, mut aside) = (true, 0.0f64);
    for row in csv.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        let y: f64 = cells[3].parse().unwrap();
        match cells[1] {
            "0" => aside = aside.max((y - 0.05).abs()),
            _ => straight &= (y + 0.05).abs() < 1e-3,
        }
    }
    assert!(
        straight,
        "robot 1's group runs no avoidance: it keeps its line"
    );
    assert!(aside > 0.3, "robot 0 stepped aside only {aside} m");
}
