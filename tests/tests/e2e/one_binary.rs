//! `fleet` is the whole program: copied alone into an empty folder (as `cargo install` leaves
//! it) and run from another directory, it starts the sim and the controller from its own
//! executable — named `fleet-sim` and `fleet-controller` for `ps` — and restarts a killed
//! controller from it too.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

/// `fleet` alone in `dir/bin/`, and an empty working directory `dir/work/` holding `scenario`.
fn lone_fleet(dir: &Path, scenario: &str) -> (PathBuf, PathBuf) {
    let bin = dir.join("bin");
    let work = dir.join("work");
    fs::create_dir_all(&bin).unwrap();
    fs::create_dir_all(&work).unwrap();
    let fleet = bin.join("fleet");
    fs::copy(self::bin("fleet"), &fleet).unwrap();
    fs::copy(config(scenario), work.join("scenario.toml")).unwrap();
    let beside: Vec<_> = fs::read_dir(&bin).unwrap().flatten().collect();
    assert_eq!(beside.len(), 1, "nothing but fleet in {}", bin.display());
    (fleet, work)
}

fn lone_run(fleet: &Path, work: &Path) -> Command {
    let mut cmd = Command::new(fleet);
    cmd.current_dir(work)
        .args(["run", "scenario.toml", "--no-plot"])
        .stdin(Stdio::null());
    cmd
}

#[test]
fn fleet_alone_in_a_folder_runs_a_scenario_from_another_directory() {
    let dir = scratch("lone-fleet");
    let (fleet, work) = lone_fleet(&dir, "tests/park-small.toml");
    let output = run_with_watchdog(lone_run(&fleet, &work), Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(
        code(output.status),
        0,
        "stdout:\n{stdout}\nstderr:\n{}",
        text(&output.stderr)
    );
    let domain = run_id(&stdout);
    assert_nothing_left(&domain);
    // The results went to runs/ under the working directory.
    let runs: Vec<_> = fs::read_dir(work.join("runs")).unwrap().flatten().collect();
    assert_eq!(runs.len(), 1);
    let summary = read_json(&runs[0].path().join("summary.json"));
    assert_eq!(summary["all_done"], true, "{summary:#}");
    assert_eq!(summary["ended_by"], "all-done");
    let done = summary["per_robot"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["done_at_s"].as_f64().is_some_and(|t| t > 0.0))
        .count();
    assert_eq!(done, 4, "{summary:#}");
    let _ = fs::remove_dir_all(&dir);
}

/// Kills a process group if the test fails while it runs (no run outlives a failed test).
struct KillGroupOnPanic(i32);

impl Drop for KillGroupOnPanic {
    fn drop(&mut self) {
        if std::thread::panicking() {
            // SAFETY: kill takes plain integers.
            unsafe { libc::kill(-self.0, libc::SIGKILL) };
        }
    }
}

/// The executable a process runs.
fn exe_of(pid: u32) -> PathBuf {
    fs::read_link(format!("/proc/{pid}/exe")).unwrap()
}

#[test]
fn the_children_are_fleet_itself_named_for_ps_and_a_restart_comes_from_it_too() {
    let dir = scratch("lone-fleet-restart");
    let (fleet, work) = lone_fleet(&dir, "tests/restart-realtime.toml");
    let out = work.join("out");
    let mut cmd = lone_run(&fleet, &work);
    cmd.arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let child = cmd.spawn().unwrap();
    let _guard = KillGroupOnPanic(child.id() as i32);
    let mut domain = None;
    wait_until(Duration::from_secs(60), "the run's two processes", || {
        domain = domain_of(&out);
        domain
            .as_ref()
            .is_some_and(|d| processes_of(d).len() >= 2 && out.join("trajectories.csv").exists())
    });
    let domain = domain.unwrap();
    // Killed once the run is under way (a controller killed while it is still creating its
    // ports is another matter: the restart test for that is the supervision's).
    wait_for_tick(&domain, 20, Duration::from_secs(60));
    let fleet = fs::canonicalize(&fleet).unwrap();
    let sim = child_pid(&domain, "fleet-sim");
    let controller = child_pid(&domain, "fleet-controller");
    assert_eq!(exe_of(sim), fleet);
    assert_eq!(exe_of(controller), fleet);

    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(controller as i32, libc::SIGKILL) };
    wait_until(Duration::from_secs(60), "the restarted controller", || {
        processes_of(&domain).iter().any(|&pid| {
            pid != controller
                && fs::read_to_string(format!("/proc/{pid}/comm"))
                    .is_ok_and(|c| c.trim() == "fleet-controlle")
        })
    });
    let restarted = child_pid(&domain, "fleet-controller");
    assert_ne!(restarted, controller);
    assert_eq!(exe_of(restarted), fleet);

    let output = wait_with_watchdog(child, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["controller_restarts"], 1, "{summary:#}");
    assert_eq!(summary["all_done"], true, "{summary:#}");
    let _ = fs::remove_dir_all(&dir);
}
