//! Results that say where a run went wrong, as a user sees them: a controller that fails in
//! `step` is reported at the simulated time it failed with the last lines of its log, and a
//! run whose controller failed for good exits 1; realtime's deadline misses and sim overruns
//! are located (tick, time, group) in `events.jsonl`, `summary.json` and the report.

use std::path::Path;
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(120);

/// `fleet run park-small` with the fixture controller misbehaving as `fixture`, and `args`.
fn run_fixture(out: &Path, fixture: &str, args: &[&str]) -> std::process::Output {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(out)
        .arg("--no-plot")
        .arg("--controller-bin")
        .arg(bin("fixture-controller"))
        .args(args)
        .env("FLEET_FIXTURE", fixture)
        // The panic's message is then among the log's last lines, as a traceback's is.
        .env("RUST_BACKTRACE", "0");
    run_with_watchdog(cmd, LIMIT)
}

/// Every line of `events.jsonl`, parsed (each must be one JSON object).
fn events(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// The times of the "at t = X s" warnings on stderr, in order.
fn warned_times(stderr: &str) -> Vec<f64> {
    stderr
        .lines()
        .filter_map(|l| l.strip_prefix("fleet: warning: at t = "))
        .map(|rest| rest.split(' ').next().unwrap().parse().unwrap())
        .collect()
}

/// A controller that panics in `step` at tick 100 (t = 2.0 s) in every epoch, as a Python
/// controller whose `step` raises there does: each failure is reported at t = 2.00 s and
/// after (a lockstep sim stands at the tick the controller did not answer) with the lines of
/// its log that say why, and when the restarts are used up the run exits 1.
#[test]
fn a_controller_that_fails_in_step_is_reported_when_it_failed_with_its_log_and_fails_the_run() {
    let dir = scratch("fails-in-step");
    let out = dir.join("run");
    let output = run_fixture(&out, "panic-from:100", &[]);
    let (stdout, stderr) = (text(&output.stdout), text(&output.stderr));
    assert_eq!(code(output.status), 1, "{stdout}\n{stderr}");
    let times = warned_times(&stderr);
    assert_eq!(
        times.len(),
        4,
        "the first controller and 3 restarts:\n{stderr}"
    );
    assert_eq!(times[0], 2.0, "the first failure is at tick 100:\n{stderr}");
    assert!(
        times.windows(2).all(|w| w[1] >= w[0]),
        "each restart fails where the one before left off: {times:?}"
    );
    // The warning quotes the log's last lines, indented, the panic's message among them.
    let warning = stderr
        .lines()
        .position(|l| l.starts_with("fleet: warning: at t = 2.00 s"))
        .unwrap();
    let quoted: Vec<&str> = stderr
        .lines()
        .skip(warning + 1)
        .take_while(|l| l.starts_with("    "))
        .collect();
    assert!(
        quoted
            .iter()
            .any(|l| l.contains("step failed on purpose at tick 100")),
        "the log's last lines follow the warning:\n{stderr}"
    );
    assert!(stderr.contains("the run could not complete"), "{stderr}");
    let failed: Vec<_> = events(&out)
        .into_iter()
        .filter(|e| e["event"] == "controller-failed" && e["epoch"] == 1)
        .collect();
    assert_eq!(failed[0]["sim_time_s"], 2.0, "{failed:?}");
    // Lockstep has no deadline to miss: nothing located, no file of the sim's.
    let summary = read_json(&out.join("summary.json"));
    assert!(summary.get("first_deadline_miss").is_none(), "{summary:#}");
    assert!(summary.get("first_sim_overrun").is_none(), "{summary:#}");
    assert!(!out.join("sim-events.jsonl").exists());
    assert_nothing_left(&run_id(&stdout));
}

/// A controller that crashes on the run's last state (tick 100 of a 2 s run) ends the run
/// with no controller in charge: exit 1 whichever the manager sees first, the crash (a
/// restart the run ends before) or the sim's end (a failure it had not seen yet; this one
/// used to exit 0).
#[test]
fn a_controller_that_crashes_on_the_last_state_fails_the_run() {
    let dir = scratch("crash-at-end");
    let out = dir.join("run");
    let args = [
        "--set",
        "scenario.duration=2",
        "--set",
        "scenario.stop-when-done=false",
    ];
    let output = run_fixture(&out, "crash-after:100", &args);
    let (stdout, stderr) = (text(&output.stdout), text(&output.stderr));
    assert_eq!(code(output.status), 1, "{stdout}\n{stderr}");
    assert!(stderr.contains("the run could not complete"), "{stderr}");
    assert_eq!(read_json(&out.join("summary.json"))["ended_by"], "duration");
    assert_nothing_left(&run_id(&stdout));
}

/// Realtime, `restart = "never"`: the controller panics in `step` at tick 140 (t = 2.8 s; or
/// the first it sees after).
/// The failure is reported no earlier than that, the run exits 1, and the ticks it left
/// unanswered are located deadline misses of its group and epoch: in `events.jsonl` (one
/// line each, the time of the tick it missed) and, first and last, in `summary.json`.
#[test]
fn a_realtime_controller_that_fails_for_good_exits_1_and_its_misses_are_located() {
    let dir = scratch("fails-for-good");
    let out = dir.join("run");
    let output = run_fixture(
        &out,
        "panic-from:140",
        &["--mode", "realtime", "--set", "supervision.restart=never"],
    );
    let (stdout, stderr) = (text(&output.stdout), text(&output.stderr));
    assert_eq!(code(output.status), 1, "{stdout}\n{stderr}");
    let times = warned_times(&stderr);
    assert_eq!(times.len(), 1, "{stderr}");
    assert!(times[0] >= 2.8, "reported before it failed: {times:?}");
    let summary = read_json(&out.join("summary.json"));
    let all = events(&out);
    let misses: Vec<_> = all
        .iter()
        .filter(|e| e["event"] == "deadline-miss")
        .collect();
    let missed_140 = misses
        .iter()
        .find(|e| e["tick"] == 140)
        .unwrap_or_else(|| panic!("tick 140's answer never came: {misses:?}"));
    assert_eq!(missed_140["group"], "fleet");
    assert_eq!(missed_140["epoch"], 1);
    assert_eq!(missed_140["sim_time_s"], 2.8);
    assert!(missed_140["waited_us"].as_f64().unwrap() > 0.0);
    assert!(missed_140["wall_s"].is_number(), "logged by the manager");
    let counted = summary["deadline_misses"].as_u64().unwrap();
    assert_eq!(misses.len() as u64, counted.min(100), "{summary:#}");
    let (first, last) = (
        &summary["first_deadline_miss"],
        &summary["last_deadline_miss"],
    );
    assert_eq!(first["tick"], misses[0]["tick"], "{summary:#}");
    assert!(last["tick"].as_u64().unwrap() >= 140, "{summary:#}");
    assert_eq!(last["group"], "fleet");
    assert!(
        stdout.contains("first deadline miss at t = "),
        "the report says where: {stdout}"
    );
    assert!(
        !out.join("sim-events.jsonl").exists(),
        "its lines are in events.jsonl"
    );
    assert_nothing_left(&run_id(&stdout));
}

/// A realtime sim stopped (SIGSTOP) for 0.3 s mid-run cannot finish its tick in time: the
/// overrun is located (tick, time, the tick's own time and how late it ended) in
/// `events.jsonl`, `summary.json` and the report, and the run still completes.
#[test]
fn a_realtime_sim_overrun_is_located() {
    let dir = scratch("sim-overrun");
    let out = dir.join("run");
    let scenario = config("tests/park-small.toml");
    let (child, domain) = start_run(
        &scenario,
        &out,
        &[
            "--mode",
            "realtime",
            "--no-plot",
            "--set",
            "scenario.duration=4",
        ],
    );
    wait_for_tick(&domain, 50, Duration::from_secs(30));
    let sim = child_pid(&domain, "fleet-sim");
    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(sim as i32, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(300));
    unsafe { libc::kill(sim as i32, libc::SIGCONT) };
    let output = wait_with_watchdog(child, LIMIT);
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}\n{}", text(&output.stderr));
    let summary = read_json(&out.join("summary.json"));
    let overruns = summary["sim_overruns"].as_u64().unwrap();
    assert!(overruns >= 1, "{summary:#}");
    let first = &summary["first_sim_overrun"];
    assert!(first["tick"].as_u64().unwrap() >= 50, "{summary:#}");
    assert!(first["late_us"].as_f64().unwrap() > 0.0, "{summary:#}");
    assert!(first["tick_us"].as_f64().unwrap() > 0.0, "{summary:#}");
    let lines: Vec<_> = events(&out)
        .into_iter()
        .filter(|e| e["event"] == "sim-overrun")
        .collect();
    assert_eq!(lines.len() as u64, overruns.min(100), "{lines:?}");
    assert_eq!(lines[0]["tick"], first["tick"]);
    let t = lines[0]["sim_time_s"].as_f64().unwrap();
    let tick = first["tick"].as_f64().unwrap();
    assert!((t - tick * 0.02).abs() < 1e-9, "{t} for tick {tick}");
    assert!(stdout.contains("first sim overrun at t = "), "{stdout}");
    assert_nothing_left(&domain);
}
