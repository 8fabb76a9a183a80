//! Trajectory and path tasks through the real sim (wheel contact, slip): tracked within a few
//! centimetres at the default gains, then parked.

use std::time::Duration;

use fleet_tests::*;

fn run(scenario: &str) -> serde_json::Value {
    run_with_csv(scenario).0
}

/// The run's summary, its trajectories.csv and what it printed.
fn run_with_csv(scenario: &str) -> (serde_json::Value, String, String) {
    let dir = scratch("tracking");
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run").arg(config(scenario)).arg("--out").arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    let csv = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    assert!(csv.starts_with(
        "t,robot,x,y,theta,v,omega,cmd_v,cmd_omega,ref_x,ref_y,claimed_ref_x,claimed_ref_y\n"
    ));
    let printed = text(&output.stdout);
    (read_json(&out.join("summary.json")), csv, printed)
}

fn assert_tracked(summary: &serde_json::Value, rms_bound: f64, max_bound: f64) {
    assert_eq!(summary["all_done"], true, "{summary:#}");
    for r in summary["per_robot"].as_array().unwrap() {
        if r["task"] == "park" {
            continue;
        }
        let rms = r["tracking_rms_m"].as_f64().unwrap();
        let max = r["tracking_max_m"].as_f64().unwrap();
        assert!(
            rms > 0.0 && rms < rms_bound,
            "robot {}: RMS {rms} m",
            r["id"]
        );
        assert!(max < max_bound, "robot {}: max {max} m", r["id"]);
        assert!(r["position_error_m"].as_f64().unwrap() < 0.1, "{r}");
        assert!(r["max_cmd_v"].as_f64().unwrap() <= 0.5 + 1e-9);
        assert!(r["max_cmd_omega"].as_f64().unwrap() <= 1.0 + 1e-9);
        assert!(r["reference_duration_s"].as_f64().unwrap() > 0.0);
        // The controller's own claim, beside the referee's measurement.
        let claimed = r["claimed_tracking_rms_m"].as_f64().unwrap();
        assert!(
            claimed > 0.0 && claimed < rms_bound,
            "robot {}: {claimed}",
            r["id"]
        );
        assert!(
            r["tracking_final_m"].as_f64().unwrap() <= max + 1e-12,
            "{r}"
        );
    }
    let tracking: Vec<f64> = summary["groups"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|g| g["tracking_rms_m"].as_f64())
        .collect();
    assert!(
        !tracking.is_empty(),
        "no group has a tracking RMS: {summary:#}"
    );
    assert!(summary["tracking_rms_m"].as_f64().unwrap() > 0.0);
}

/// The built-in controller's flatness tracker follows the reference the sim publishes: the
/// point it says it tracks (`claimed_ref_*`) is the published one (`ref_*`) at every tick it
/// tracks, through the real processes.
#[test]
fn the_builtin_tracks_the_published_reference() {
    let (summary, csv, printed) = run_with_csv("course.toml");
    assert_tracked(&summary, 0.02, 0.05);
    // The report has the referee's tracking line and column.
    let rms = summary["tracking_rms_m"].as_f64().unwrap();
    assert!(
        printed.contains(&format!("tracking (referee) RMS {rms:.4} m"))
            && printed.contains("track rms m"),
        "{printed}"
    );
    let mut tracked = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 13, "{line}");
        // Every row of a trajectory task has the published reference.
        assert!(!f[9].is_empty() && !f[10].is_empty(), "{line}");
        if !f[11].is_empty() {
            assert_eq!((f[9], f[10]), (f[11], f[12]), "{line}");
            tracked += 1;
        }
    }
    assert!(tracked > 500, "{tracked} rows while tracking");
}

#[test]
fn the_course_trajectory_is_tracked_and_parked() {
    let s = run("course.toml");
    assert_tracked(&s, 0.02, 0.05);
    let r = &s["per_robot"][0];
    assert_eq!(r["task"], "trajectory");
    // 15 s is infeasible at 0.9 of the limits in places: the reference was slowed there.
    assert!(r["reference_duration_s"].as_f64().unwrap() > 15.0, "{r}");
}

#[test]
fn paths_around_obstacles_are_tracked_by_both_trackers() {
    let s = run("obstacles.toml");
    assert_tracked(&s, 0.03, 0.08);
    let tasks: Vec<_> = s["per_robot"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["task"].clone())
        .collect();
    assert_eq!(tasks, ["path", "path", "trajectory"]);
}

#[test]
fn a_mixed_fleet_tracks_and_parks() {
    let s = run("mixed.toml");
    assert_tracked(&s, 0.03, 0.1);
    let parks = s["per_robot"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["task"] == "park")
        .count();
    assert_eq!(parks, 12);
    // Parking robots have no tracking fields.
    assert!(s["per_robot"][4].get("tracking_rms_m").is_none());
}
