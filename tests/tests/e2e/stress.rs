//! `fleet stress` on a tiny ramp writes a well-formed stress.json: a test of the tool, not of
//! the machine's speed (no timing is asserted).

use std::time::Duration;

use fleet_tests::*;

#[test]
fn a_tiny_stress_ramp_writes_a_well_formed_report() {
    let dir = scratch("stress");
    let out = dir.join("stress");
    let mut cmd = fleet();
    cmd.args([
        "stress",
        "--robots",
        "10,50",
        "--seconds",
        "2",
        "--pin",
        "same",
        "--out",
    ])
    .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    assert!(
        stdout.contains("robots") && stdout.contains("misses"),
        "a table: {stdout}"
    );
    let report = read_json(&out.join("stress.json"));
    let sizes = report["sizes"].as_array().unwrap();
    assert_eq!(sizes.len(), 2, "{report:#}");
    for (size, n) in sizes.iter().zip([10, 50]) {
        assert_eq!(size["robots"], n);
        for key in [
            "deadline_misses",
            "peak_rss_mb",
            "shm_mb",
            "realtime_factor",
        ] {
            assert!(size[key].is_number(), "{key} in {size}");
        }
        for (group, keys) in [
            ("round_trip_us", &["p50", "p99", "max"][..]),
            ("tick_jitter_us", &["p99"]),
            ("cpu_percent", &["sim", "controller"]),
        ] {
            for key in keys {
                assert!(
                    size[group][key].as_f64().is_some_and(|v| v >= 0.0),
                    "{group}.{key} in {size}"
                );
            }
        }
        assert!(size["held"].is_boolean(), "held in {size}");
        // Each size ran whole: 2 s at the stress scenario's 50 Hz, ended by its duration.
        assert_eq!(size["expected_ticks"], 100, "{size}");
        assert_eq!(size["ticks"], 100, "{size}");
        assert_eq!(size["ended_by"], "duration", "{size}");
        if size["held"] == true {
            assert_eq!(size["deadline_misses"], 0, "{size}");
            assert_eq!(size["sim_overruns"], 0, "{size}");
        }
        assert!(
            size["peak_rss_mb"].as_f64().unwrap() > 1.0,
            "three processes use some memory: {size}"
        );
        assert!(size["shm_mb"].as_f64().unwrap() > 0.0, "{size}");
        // Each size ran as a real realtime run with its own results.
        let run = read_json(
            &std::path::Path::new(size["run_dir"].as_str().unwrap()).join("summary.json"),
        );
        assert_eq!(run["robots"], n);
        assert_eq!(run["mode"], "realtime");
    }
    let max = report["max_robots"].as_u64().unwrap();
    assert!(max == 0 || max == 10 || max == 50, "{report:#}");
}

#[test]
fn stress_refuses_bad_input() {
    let mut cmd = fleet();
    cmd.args(["stress", "--robots", "10,0"]);
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    assert_eq!(code(output.status), 2);
    assert!(text(&output.stderr).contains("--robots"));
    let mut cmd = fleet();
    cmd.args(["stress", "--seconds=-1"]);
    assert_eq!(
        code(run_with_watchdog(cmd, Duration::from_secs(30)).status),
        2
    );
}

#[test]
fn stress_outside_a_checkout_runs_its_built_in_scenario() {
    let dir = scratch("stress-anywhere");
    let out = dir.join("stress");
    let mut cmd = fleet();
    cmd.current_dir(&dir)
        .args(["stress", "--robots", "10", "--seconds", "1", "--out"])
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    let written = out.join("stress-scenario.toml");
    assert!(stdout.contains(&written.display().to_string()), "{stdout}");
    assert_eq!(
        std::fs::read_to_string(&written).unwrap(),
        std::fs::read_to_string(config("stress.toml")).unwrap(),
        "the built-in copy is the shipped configs/stress.toml"
    );
    let report = read_json(&out.join("stress.json"));
    assert_eq!(report["sizes"][0]["robots"], 10, "{report:#}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sim that cannot keep up never reads as held: 1,000 physics steps per 100 ms tick for
/// 4,000 robots is many times more physics than one core does in real time, so the sim overruns
/// its ticks while the controller still answers each in time. The size has overruns, its
/// `held` is false, and the largest fleet in real time is none.
#[test]
fn a_sim_that_cannot_keep_up_never_reads_as_held() {
    let dir = scratch("stress-behind");
    let stress = std::fs::read_to_string(config("stress.toml")).unwrap();
    let behind = stress.replace(
        "[timing]\nmode = \"realtime\"\n",
        "[timing]\nmode = \"realtime\"\nphysics-hz = 10000\ncontrol-hz = 10\n",
    );
    assert_ne!(
        behind, stress,
        "configs/stress.toml has its [timing] section"
    );
    let scenario = write_scenario(&dir, "behind.toml", &behind);
    let out = dir.join("stress");
    let mut cmd = fleet();
    cmd.arg("stress")
        .arg(&scenario)
        .args([
            "--robots",
            "4000",
            "--seconds",
            "0.5",
            "--pin",
            "same",
            "--out",
        ])
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(300));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    let report = read_json(&out.join("stress.json"));
    let size = &report["sizes"][0];
    assert_eq!(size["robots"], 4000, "{report:#}");
    assert!(
        size["sim_overruns"].as_u64().unwrap() > 0,
        "the sim cannot keep up: {size}"
    );
    assert_eq!(size["held"], false, "{size}");
    assert_eq!(report["max_robots"], 0, "{report:#}");
    assert_eq!(report["all_held"], false, "{report:#}");
    let verdict =
        "no size held real time (zero deadline misses, zero overruns); did not hold: 4000";
    assert_eq!(report["verdict"], verdict, "{report:#}");
    assert!(stdout.contains(verdict), "{stdout}");
    let row = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("4000 "))
        .unwrap_or_else(|| panic!("a row for 4000 robots: {stdout}"));
    assert!(row.trim_end().ends_with("no"), "held: no in {row}");
    let log = std::fs::read_to_string(out.join("robots-4000.log")).unwrap();
    assert_nothing_left(&run_id(&log));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--start` and `--max-robots` bound the ramp and `--controller` runs one's own program at
/// every size: a ramp of 2 then 3 robots (the cap, run last) of the example controller. Which
/// sizes held is the machine's business; the test checks that the sizes are the ramp's, that
/// each ran the program asked for, and that the verdict says what the sizes showed.
#[test]
fn a_capped_ramp_runs_ones_own_controller_and_its_verdict_is_what_the_sizes_showed() {
    let dir = scratch("stress-capped");
    let out = dir.join("stress");
    let program = bin("example-controller");
    let mut cmd = fleet();
    cmd.args([
        "stress",
        "--start",
        "2",
        "--max-robots",
        "3",
        "--seconds",
        "0.5",
    ])
    .args(["--pin", "same", "--controller"])
    .arg(program.display().to_string())
    .arg("--out")
    .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    let report = read_json(&out.join("stress.json"));
    assert!(
        report["controller"]
            .as_str()
            .is_some_and(|c| c.contains("example-controller")),
        "{report:#}"
    );
    let sizes = report["sizes"].as_array().unwrap();
    let robots: Vec<u64> = sizes
        .iter()
        .map(|s| s["robots"].as_u64().unwrap())
        .collect();
    assert_eq!(robots[0], 2, "the ramp starts at --start: {report:#}");
    assert!(robots.iter().all(|&n| (1..=3).contains(&n)), "{robots:?}");
    for size in sizes {
        let run_dir = std::path::Path::new(size["run_dir"].as_str().unwrap());
        let summary = read_json(&run_dir.join("summary.json"));
        assert!(
            summary["groups"][0]["program"]
                .to_string()
                .contains("example-controller"),
            "each size ran the program asked for: {}",
            summary["groups"][0]
        );
        assert!(
            !run_dir.join(".fleet.lock").exists(),
            "a finished run keeps no lock file"
        );
        let log =
            std::fs::read_to_string(out.join(format!("robots-{}.log", size["robots"]))).unwrap();
        assert_nothing_left(&run_id(&log));
    }
    let held: Vec<bool> = sizes.iter().map(|s| s["held"] == true).collect();
    let verdict = report["verdict"].as_str().unwrap();
    assert!(stdout.contains(verdict), "printed: {stdout}");
    if held.iter().all(|h| *h) {
        assert_eq!(robots, [2, 3], "all held: the ramp ran up to its cap");
        assert_eq!(report["all_held"], true);
        assert_eq!(
            verdict,
            "all sizes held real time (zero deadline misses, zero overruns) up to \
             --max-robots 3: the largest fleet in real time is at least 3 robots"
        );
    } else {
        assert_eq!(report["all_held"], false);
        assert!(
            verdict.contains("did not hold") && !verdict.contains("all sizes held"),
            "{verdict}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
