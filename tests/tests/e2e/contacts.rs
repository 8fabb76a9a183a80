//! Robot–robot contacts through the real binaries: summary.json's `collisions` (contact starts,
//! in all and per robot) and `min_clearance_m` (the smallest footprint-to-footprint distance
//! over the run), and `fleet report` showing them.

use std::path::Path;
use std::time::Duration;

use fleet_tests::*;
use serde_json::Value;

/// `fleet run` to its end (lockstep, the default); exit 0, nothing left. The report and
/// summary.json.
fn run(dir: &Path, name: &str, scenario_text: &str) -> (String, Value) {
    let scenario = write_scenario(dir, &format!("{name}.toml"), scenario_text);
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .arg("--no-plot");
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(
        code(output.status),
        0,
        "{name}: stdout:\n{stdout}\nstderr:\n{}",
        text(&output.stderr)
    );
    assert_nothing_left(&run_id(&stdout));
    (stdout, read_json(&out.join("summary.json")))
}

fn robots(s: &Value) -> &Vec<Value> {
    s["per_robot"].as_array().unwrap()
}

/// Two robots on the x axis, each parking at the other's start facing the same way: with
/// nothing to keep them apart they drive into each other and push.
const HEAD_ON: &str = "[scenario]\nname = \"head-on\"\nduration = 12.0\n\
    [world]\nsize = [20.0, 10.0]\n\
    [[robots]]\nstart = [-3.0, 0.0, 0.0]\npark = [3.0, 0.0, 0.0]\n\
    [[robots]]\nstart = [3.0, 0.0, 3.14159265]\npark = [-3.0, 0.0, 3.14159265]\n";

#[test]
fn robots_driven_head_on_count_their_collision_and_touch() {
    let dir = scratch("contacts-head-on");
    let (report, s) = run(&dir, "head-on", HEAD_ON);
    let total = s["collisions"].as_u64().expect("collisions in summary.json");
    assert!(total >= 1, "no collision counted: {s:#}");
    for r in robots(&s) {
        // One pair: each robot took part in every start.
        assert_eq!(r["collisions"].as_u64(), Some(total), "{r}");
        assert_eq!(r["min_clearance_m"].as_f64(), Some(0.0), "{r}");
        assert_eq!(r["done"], false, "{r}");
    }
    assert!(
        report.contains(&format!("collisions {total}")),
        "the report does not show the collisions:\n{report}"
    );
}

/// Two robots 20 m apart on the x axis, both parking 2 m further along +x: they never come
/// closer than 20 m less a footprint's length (0.40 m by default).
const FAR_APART: &str = "[scenario]\nname = \"far-apart\"\nduration = 15.0\n\
    [world]\nsize = [40.0, 10.0]\n\
    [[robots]]\nstart = [-10.0, 0.0, 0.0]\npark = [-8.0, 0.0, 0.0]\n\
    [[robots]]\nstart = [10.0, 0.0, 0.0]\npark = [12.0, 0.0, 0.0]\n";

#[test]
fn robots_far_apart_count_none_and_keep_their_clearance() {
    let dir = scratch("contacts-far-apart");
    let (report, s) = run(&dir, "far-apart", FAR_APART);
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    for r in robots(&s) {
        assert_eq!(r["collisions"], 0, "{r}");
        let c = r["min_clearance_m"].as_f64().expect("a clearance");
        assert!((c - 19.6).abs() < 0.02, "clearance {c}, expected ≈ 19.6: {r}");
    }
    assert!(
        report.contains("collisions 0"),
        "the report does not show the collisions:\n{report}"
    );
}

#[test]
fn a_robot_alone_has_no_clearance() {
    let dir = scratch("contacts-alone");
    let (_, s) = run(
        &dir,
        "alone",
        "[scenario]\nduration = 5.0\n[world]\nsize = [10.0, 10.0]\n\
         [[robots]]\nstart = [-4.0, 0.0, 3.14159265]\npark = [-4.0, 0.0, 0.0]\n",
    );
    assert_eq!(s["collisions"], 0);
    let r = &robots(&s)[0];
    assert_eq!(r["collisions"], 0, "{r}");
    assert!(r.get("min_clearance_m").is_none(), "{r}");
}
