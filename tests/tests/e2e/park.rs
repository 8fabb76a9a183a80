//! A small scenario parks every robot through the real binaries, and leaves nothing behind.

use std::time::Duration;

use fleet_tests::*;

#[test]
fn a_small_fleet_parks_and_leaves_nothing_behind() {
    let dir = scratch("park");
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(
        code(output.status),
        0,
        "stdout:\n{stdout}\nstderr:\n{}",
        text(&output.stderr)
    );
    let domain = run_id(&stdout);
    assert_nothing_left(&domain);

    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["robots"], 4);
    assert_eq!(summary["mode"], "lockstep");
    assert_eq!(summary["all_done"], true, "{summary:#}");
    assert_eq!(summary["ended_by"], "all-done");
    assert_eq!(summary["watchdog_stops"], 0);
    assert!(
        summary["sim_time_s"].as_f64().unwrap() < 30.0,
        "stopped when done"
    );
    for r in summary["per_robot"].as_array().unwrap() {
        assert_eq!(r["task"], "park");
        // Parked means within the scenario's default tolerances (0.05 m, 0.1 rad), give or
        // take what the latch's hysteresis allows after the last report.
        assert!(r["position_error_m"].as_f64().unwrap() < 0.1, "{r}");
        assert!(r["heading_error_rad"].as_f64().unwrap() < 0.2, "{r}");
        assert!(r["done_at_s"].as_f64().unwrap() > 0.0, "{r}");
    }
    // The robot that started on its goal facing the wrong way turned around in place.
    let r2 = &summary["per_robot"][2];
    assert!(r2["position_error_m"].as_f64().unwrap() < 0.05, "{r2}");

    let csv = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("t,robot,x,y,theta,v,omega,cmd_v,cmd_omega,ref_x,ref_y,claimed_ref_x,claimed_ref_y")
    );
    let ticks = summary["ticks"].as_u64().unwrap() as usize;
    assert_eq!(
        lines.count(),
        ticks * 4,
        "one row per robot per control tick"
    );
    assert!(stdout.contains("tasks done 4/4"), "{stdout}");
}

#[test]
fn record_every_thins_the_csv_and_zero_turns_it_off() {
    let dir = scratch("record-every");
    for (k, expect_rows) in [(5u64, true), (0, false)] {
        let out = dir.join(format!("k{k}"));
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(config("tests/park-small.toml"))
            .arg("--out")
            .arg(&out)
            .args(["--record-every", &k.to_string()]);
        let output = run_with_watchdog(cmd, Duration::from_secs(120));
        assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
        let summary = read_json(&out.join("summary.json"));
        let ticks = summary["ticks"].as_u64().unwrap();
        let csv = out.join("trajectories.csv");
        assert_eq!(csv.exists(), expect_rows);
        if expect_rows {
            let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64 - 1;
            assert_eq!(rows, ticks.div_ceil(k) * 4);
        }
    }
}

#[test]
fn sim_and_controller_started_by_hand_park_and_leave_nothing() {
    let dir = scratch("by-hand");
    let domain = format!("by-hand-{}", std::process::id());
    let scenario = config("tests/park-small.toml");
    let mut sim = std::process::Command::new(bin("fleet-sim"));
    sim.arg("--scenario")
        .arg(&scenario)
        .args(["--domain", &domain])
        .arg("--out")
        .arg(dir.join("out"));
    let sim = {
        use std::os::unix::process::CommandExt;
        sim.stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .process_group(0)
            .spawn()
            .unwrap()
    };
    let mut ctl = std::process::Command::new(bin("fleet-controller"));
    ctl.arg("--scenario")
        .arg(&scenario)
        .args(["--domain", &domain]);
    let ctl_out = run_with_watchdog(ctl, Duration::from_secs(120));
    let sim_out = wait_with_watchdog(sim, Duration::from_secs(120));
    assert_eq!(code(sim_out.status), 0, "{}", text(&sim_out.stderr));
    assert_eq!(code(ctl_out.status), 0, "{}", text(&ctl_out.stderr));
    assert_eq!(read_json(&dir.join("out/summary.json"))["all_done"], true);
    assert_nothing_left(&domain);
}
