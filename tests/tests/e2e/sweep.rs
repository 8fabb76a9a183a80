//! `fleet sweep`: a study's runs, its tables from their summaries, resuming, failures recorded,
//! the same bytes however and wherever it ran (other --jobs, another folder, a plan run by GNU
//! parallel then --collect), Ctrl-C, and bad study files.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(300);

/// A study of the demo cut to 8 robots: two values of k1, `seeds`, and `extra` lines.
fn write_study(dir: &Path, seeds: &str, extra: &str) -> PathBuf {
    let text = format!(
        "[study]\nscenario = {:?}\nseeds = {seeds}\n{extra}\n\
         [vary]\n\"controller.parking.k1\" = [0.5, 1.0]\n\
         [set]\n\"fleet.count\" = 7\n",
        config("demo.toml").display().to_string()
    );
    write_scenario(dir, "study.toml", &text)
}

fn sweep(study: &Path, out: &Path, args: &[&str]) -> (i32, String, String) {
    let mut cmd = fleet();
    cmd.arg("sweep").arg(study).arg("--out").arg(out).args(args);
    let output = run_with_watchdog(cmd, LIMIT);
    (
        code(output.status),
        text(&output.stdout),
        text(&output.stderr),
    )
}

fn sweep_ok(study: &Path, out: &Path, args: &[&str]) -> String {
    let (code, stdout, stderr) = sweep(study, out, args);
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    stdout + &stderr
}

fn csv(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

fn column(rows: &[Vec<String>], name: &str) -> usize {
    rows[0]
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", rows[0]))
}

#[test]
fn each_row_is_its_runs_summary_and_a_second_sweep_skips_what_is_done() {
    let dir = scratch("sweep-rows");
    let study = write_study(&dir, "[1, 2]", "jobs = 2");
    let out = dir.join("study");
    sweep_ok(&study, &out, &[]);
    let rows = csv(&out.join("study.csv"));
    assert_eq!(rows.len(), 1 + 4, "a header and 2 cells × 2 seeds");
    let (run, k1, seed, status) = (
        column(&rows, "run"),
        column(&rows, "controller.parking.k1"),
        column(&rows, "seed"),
        column(&rows, "status"),
    );
    for row in &rows[1..] {
        assert_eq!(row[status], "finished", "{row:?}");
        let s = read_json(&out.join(&row[run]).join("summary.json"));
        let robots = s["per_robot"].as_array().unwrap();
        let done = robots.iter().filter(|r| r["done"] == true).count();
        let makespan = robots
            .iter()
            .filter_map(|r| r["done_at_s"].as_f64())
            .fold(f64::NEG_INFINITY, f64::max);
        let worst = robots
            .iter()
            .map(|r| r["position_error_m"].as_f64().unwrap())
            .fold(0.0, f64::max);
        let get = |name: &str| row[column(&rows, name)].clone();
        assert_eq!(get("done"), done.to_string());
        assert_eq!(get("all_done"), s["all_done"].to_string());
        assert_eq!(get("makespan_s").parse::<f64>().unwrap(), makespan);
        assert_eq!(get("position_error_max_m").parse::<f64>().unwrap(), worst);
        assert_eq!(get("collisions"), s["collisions"].to_string());
        // The run had its settings: its frozen scenario says so.
        let frozen = std::fs::read_to_string(out.join(&row[run]).join("scenario.toml")).unwrap();
        assert!(
            frozen.contains(&format!("seed = {}", row[seed])),
            "{frozen}"
        );
        let k1_line = format!("k1 = {}", row[k1]);
        assert!(frozen.contains(&k1_line), "{k1_line} in\n{frozen}");
    }
    let makespans: Vec<&str> = rows[1..]
        .iter()
        .map(|r| r[column(&rows, "makespan_s")].as_str())
        .collect();
    assert_ne!(
        makespans[0], makespans[2],
        "k1 changes how long parking takes"
    );
    // The cells: n, mean and the rest over each cell's two seeds.
    let cells = csv(&out.join("cells.csv"));
    assert_eq!(cells.len(), 1 + 2);
    let (n, mean) = (
        column(&cells, "makespan_s_n"),
        column(&cells, "makespan_s_mean"),
    );
    assert_eq!(cells[1][n], "2");
    let m0: f64 = makespans[0].parse().unwrap();
    let m1: f64 = makespans[1].parse().unwrap();
    assert_eq!(cells[1][mean].parse::<f64>().unwrap(), (m0 + m1) / 2.0);
    let png = std::fs::read(out.join("study.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let json = read_json(&out.join("study.json"));
    assert_eq!(json["runs"].as_array().unwrap().len(), 4);
    assert_eq!(json["sweep"]["runs_run"], 4);

    // Run again: nothing to do, the run folders untouched.
    let summary = out.join(&rows[1][run]).join("summary.json");
    let before = std::fs::metadata(&summary).unwrap().modified().unwrap();
    let said = sweep_ok(&study, &out, &[]);
    assert!(said.contains("4 of 4 runs done already"), "{said}");
    assert_eq!(
        std::fs::metadata(&summary).unwrap().modified().unwrap(),
        before
    );
    assert_eq!(csv(&out.join("study.csv")), rows, "the same table");
    // One more seed: only its runs run.
    let study = write_study(&dir, "[1, 2, 3]", "jobs = 2");
    let said = sweep_ok(&study, &out, &[]);
    assert!(said.contains("4 of 6 runs done already"), "{said}");
    assert_eq!(csv(&out.join("study.csv")).len(), 1 + 6);
    assert_eq!(read_json(&out.join("study.json"))["sweep"]["runs_run"], 2);
}

#[test]
fn the_same_study_gives_the_same_tables_with_other_jobs_elsewhere_and_through_a_plan() {
    let dir = scratch("sweep-bytes");
    let study = write_study(&dir, "[4, 5]", "");
    let (a, b, c) = (dir.join("a"), dir.join("elsewhere/b"), dir.join("c"));
    sweep_ok(&study, &a, &["--jobs", "1"]);
    sweep_ok(&study, &b, &["--jobs", "2"]);
    // The plan, run by GNU parallel as a cluster's scheduler would, then collected.
    let (code, plan, stderr) = sweep(&study, &c, &["--plan"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(plan, std::fs::read_to_string(c.join("plan.txt")).unwrap());
    assert_eq!(plan.lines().count(), 4);
    assert!(
        plan.lines()
            .all(|l| l.contains(" run ") && l.contains("--out")),
        "{plan}"
    );
    assert!(!c.join("runs/cell-00-seed-4").exists() && !c.join("study.csv").exists());
    let mut parallel = Command::new("parallel");
    parallel
        .args(["--jobs", "2", "--halt", "now,fail=1", "::::"])
        .arg(c.join("plan.txt"))
        .current_dir(&dir);
    if let Err(e) = Command::new("parallel").arg("--version").output() {
        panic!("GNU parallel is needed (Debian package `parallel`; .ci/run installs it): {e}");
    }
    let output = run_with_watchdog(parallel, LIMIT);
    assert_eq!(code_of(&output), 0, "{}", text(&output.stderr));
    sweep_ok(&study, &c, &["--collect"]);
    for file in ["study.csv", "cells.csv"] {
        let bytes = std::fs::read(a.join(file)).unwrap();
        assert_eq!(
            bytes,
            std::fs::read(b.join(file)).unwrap(),
            "{file}: --jobs 1 and 2"
        );
        assert_eq!(
            bytes,
            std::fs::read(c.join(file)).unwrap(),
            "{file}: local and plan"
        );
    }
    let seeds = csv(&a.join("study.csv"));
    let err = column(&seeds, "position_error_mean_m");
    assert_ne!(seeds[1][err], seeds[2][err], "two seeds, two fleets");
    assert!(
        read_json(&c.join("study.json"))["sweep"].is_null(),
        "collected, not swept"
    );
}

fn code_of(o: &std::process::Output) -> i32 {
    code(o.status)
}

#[test]
fn a_run_that_cannot_run_is_a_failed_row_and_missing_runs_are_said() {
    let dir = scratch("sweep-failed");
    let text = format!(
        "[study]\nscenario = {:?}\nseeds = [1]\n[vary]\n\"controller.parking.k1\" = [0.8, -1.0]\n\
         [set]\n\"fleet.count\" = 3\n",
        config("demo.toml").display().to_string()
    );
    let study = write_scenario(&dir, "study.toml", &text);
    let out = dir.join("study");
    let (code, stdout, stderr) = sweep(&study, &out, &[]);
    assert_eq!(code, 1, "a failed run: exit 1\n{stdout}\n{stderr}");
    assert!(stdout.contains("1 finished, 1 FAILED"), "{stdout}");
    let rows = csv(&out.join("study.csv"));
    let (status, why) = (column(&rows, "status"), column(&rows, "why"));
    assert_eq!(rows[1][status], "finished");
    assert_eq!(rows[2][status], "failed");
    let why = &rows[2][why..].join(",");
    assert!(why.contains("refused") && why.contains("k1"), "{why}");
    assert!(
        !out.join("runs/cell-01-seed-1").exists(),
        "a refused run does not start"
    );
    // Collected where nothing ran: every runnable run is missing.
    let empty = dir.join("empty");
    let (code, stdout, _) = sweep(&study, &empty, &["--collect"]);
    assert_eq!(code, 1);
    assert!(
        stdout.contains("0 finished, 1 FAILED") && stdout.contains("1 missing"),
        "{stdout}"
    );
    assert_eq!(csv(&empty.join("study.csv"))[1][status], "missing");
}

#[test]
fn ctrl_c_keeps_the_finished_runs_and_the_next_sweep_finishes_the_study() {
    let dir = scratch("sweep-interrupt");
    let study = write_study(&dir, "{ from = 1, count = 10 }", "");
    let out = dir.join("study");
    let mut cmd = fleet();
    cmd.arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "1"]);
    cmd.stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .process_group(0);
    let child = cmd.spawn().unwrap();
    let pid = child.id() as i32;
    let first = out.join("runs/cell-00-seed-1/summary.json");
    assert!(wait_for_file(&first, LIMIT), "the first run never finished");
    // SAFETY: kill takes plain integers; the sweep is our child.
    unsafe { libc::kill(pid, libc::SIGINT) };
    let output = wait_with_watchdog(child, LIMIT);
    assert_eq!(code(output.status), 130, "{}", text(&output.stderr));
    let rows = csv(&out.join("study.csv"));
    let status = column(&rows, "status");
    let finished = rows[1..].iter().filter(|r| r[status] == "finished").count();
    assert!((1..20).contains(&finished), "{rows:?}");
    assert_eq!(rows[1][status], "finished");
    let stray = processes_with_arg(&out.join("runs/cell-00-seed-2").display().to_string());
    assert!(stray.is_empty(), "runs left alive: {stray:?}");
    let said = sweep_ok(&study, &out, &[]);
    assert!(
        said.contains(&format!("{finished} of 20 runs done already")),
        "{said}"
    );
    let fresh = dir.join("fresh");
    sweep_ok(&study, &fresh, &[]);
    assert_eq!(
        std::fs::read(out.join("study.csv")).unwrap(),
        std::fs::read(fresh.join("study.csv")).unwrap(),
        "an interrupted and finished study is the study"
    );
}

#[test]
fn a_bad_study_is_refused_by_key_and_leaves_nothing() {
    let dir = scratch("sweep-bad");
    let out = dir.join("never");
    for (extra, words) in [
        ("seeds = []", &["study.seeds", "at least one"][..]),
        (
            "seeds = [1]\nmetrics = [\"speed\"]",
            &["study.metrics", "speed"],
        ),
        (
            "seeds = [1]\ncombine = \"zip\"\n[vary]\na = [1]\nb = [1, 2]",
            &["vary.b", "as long"],
        ),
        (
            "seeds = [1]\n[vary]\n\"controller.parking.k1\" = [-1.0]",
            &["no run of the study can run", "k1"],
        ),
    ] {
        let text = format!(
            "[study]\nscenario = {:?}\n{extra}\n",
            config("demo.toml").display().to_string()
        );
        let study = write_scenario(&dir, "bad.toml", &text);
        let (code, _, stderr) = sweep(&study, &out, &[]);
        assert_eq!(code, 2, "{extra}: {stderr}");
        for w in words {
            assert!(stderr.contains(w), "{w:?} in {stderr}");
        }
        assert!(!out.exists(), "{extra}: the folder was made");
    }
    // A remote group's runs would each wait for a `fleet join`: refused up front.
    let text = format!(
        "[study]\nscenario = {:?}\nseeds = [1]\n",
        config("groups-remote.toml").display().to_string()
    );
    let remote = write_scenario(&dir, "remote.toml", &text);
    let (code, _, stderr) = sweep(&remote, &out, &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("is remote"), "{stderr}");
    assert!(!out.exists());
    let (code, _, stderr) = sweep(&dir.join("no-such.toml"), &out, &[]);
    assert_eq!(code, 2);
    assert!(stderr.contains("no-such.toml"), "{stderr}");
    // A folder a sweep holds is refused to a second one.
    let study = write_study(&dir, "[1]", "");
    let held = dir.join("held");
    std::fs::create_dir_all(&held).unwrap();
    let lock = std::fs::File::create(held.join(".fleet.lock")).unwrap();
    // SAFETY: flock on a descriptor we own.
    assert_eq!(
        unsafe { libc::flock(std::os::fd::AsRawFd::as_raw_fd(&lock), libc::LOCK_EX) },
        0
    );
    let (code, _, stderr) = sweep(&study, &held, &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("in use"), "{stderr}");
}

#[test]
fn a_study_by_another_path_is_the_same_study_and_an_edited_one_never_counts_old_results() {
    let dir = scratch("sweep-edited");
    std::fs::copy(config("demo.toml"), dir.join("demo.toml")).unwrap();
    let text = "[study]\nscenario = \"demo.toml\"\nseeds = [1]\n\
                [vary]\n\"controller.parking.k1\" = [0.5, 1.0]\n[set]\n\"fleet.count\" = 3\n";
    let study = write_scenario(&dir, "study.toml", text);
    let out = dir.join("study");
    sweep_ok(&study, &out, &[]);
    // By another path (the frozen files' heading comments name the scenario by it): skipped.
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let said = sweep_ok(&dir.join("sub/../study.toml"), &out, &[]);
    assert!(said.contains("2 of 2 runs done already"), "{said}");
    // k1 = 1.0 becomes 3.0: collected before a sweep ran it, its folder's results are not it.
    std::fs::write(&study, text.replace("[0.5, 1.0]", "[0.5, 3.0]")).unwrap();
    let (code, stdout, stderr) = sweep(&study, &out, &["--collect"]);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    let rows = csv(&out.join("study.csv"));
    let status = column(&rows, "status");
    assert_eq!(rows[1][status], "finished");
    assert_eq!(rows[2][status], "failed", "{rows:?}");
    assert!(rows[2].join(",").contains("another scenario"), "{rows:?}");
    // The sweep runs it, and then it counts.
    sweep_ok(&study, &out, &[]);
    let rows = csv(&out.join("study.csv"));
    assert_eq!(rows[2][status], "finished");
    let frozen = std::fs::read_to_string(out.join("runs/cell-01-seed-1/scenario.toml")).unwrap();
    assert!(frozen.contains("k1 = 3.0"), "{frozen}");
}
