//! The crowd settings from the outside: `[controller.avoidance]`, `timing.pipeline` and
//! `timing.physics-threads` are shown by `fleet check` and refused, naming the key (a file's
//! unknown key or wrong type: the parser's message, naming the field and its line), by
//! `fleet check`, `fleet run` and `fleet stress` (exit 2, nothing started, nothing left).

use std::path::Path;
use std::time::Duration;

use fleet_tests::*;

/// park-small with `extra` appended (whole TOML sections).
fn park_small_with(dir: &Path, name: &str, extra: &str) -> std::path::PathBuf {
    let base = std::fs::read_to_string(config("tests/park-small.toml")).unwrap();
    write_scenario(dir, name, &format!("{base}\n{extra}"))
}

/// `fleet ARGS…` exits 2 naming `needle` on stderr, printing no run id. Returns stderr.
fn refused(args: &[&std::ffi::OsStr], needle: &str) -> String {
    let mut cmd = fleet();
    cmd.args(args);
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 2, "{args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: the message should name {needle:?}: {stderr}"
    );
    assert!(
        !text(&output.stdout).contains("fleet: run "),
        "{args:?}: a run was started"
    );
    stderr
}

fn os(s: &str) -> &std::ffi::OsStr {
    s.as_ref()
}

#[test]
fn fleet_check_shows_pipelined_lockstep_worker_threads_and_avoidance() {
    let dir = scratch("check-crowd");
    let plain = park_small_with(&dir, "plain.toml", "");
    let mut cmd = fleet();
    cmd.arg("check").arg(&plain);
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    assert!(stdout.contains("lockstep mode, "), "{stdout}");
    assert!(!stdout.contains("(pipelined)"), "{stdout}");
    assert!(!stdout.contains("worker threads"), "unset: {stdout}");
    assert!(stdout.contains("  avoidance  off\n"), "{stdout}");

    let crowd = park_small_with(
        &dir,
        "crowd.toml",
        "[timing]\npipeline = true\nphysics-threads = 2\n\n\
         [controller.avoidance]\nenabled = true\ntime-horizon = 3.5\nneighbours = 4\nradius = 0.6\n",
    );
    let mut cmd = fleet();
    cmd.arg("check").arg(&crowd);
    let output = run_with_watchdog(cmd, Duration::from_secs(30));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    assert!(stdout.contains("lockstep mode (pipelined), "), "{stdout}");
    assert!(stdout.contains("  physics    2 worker threads"), "{stdout}");
    assert!(
        stdout.contains(
            "  avoidance  on (time-horizon 3.5 s, 4 neighbours, radius 0.6 m, obstacle-horizon 1 s)"
        ),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fleet_check_refuses_bad_crowd_settings_naming_the_key() {
    let dir = scratch("check-crowd-bad");
    for (i, (extra, key)) in [
        (
            "[controller.avoidance]\nhorizon = 2.0\n",
            "unknown field `horizon`",
        ),
        (
            "[controller.avoidance]\nneighbours = 0\n",
            "controller.avoidance.neighbours",
        ),
        (
            "[controller.avoidance]\nradius = -1.0\n",
            "controller.avoidance.radius",
        ),
        (
            "[controller.avoidance]\ntime-horizon = 61.0\n",
            "controller.avoidance.time-horizon",
        ),
        (
            "[controller.avoidance]\nenabled = \"maybe\"\n",
            "expected a boolean",
        ),
        ("[timing]\nphysics-threads = 65\n", "timing.physics-threads"),
    ]
    .into_iter()
    .enumerate()
    {
        let file = park_small_with(&dir, &format!("bad-{i}.toml"), extra);
        refused(&[os("check"), file.as_os_str()], key);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fleet_run_refuses_bad_avoidance_sets_and_starts_nothing() {
    let dir = scratch("run-crowd-bad");
    let scenario = config("tests/park-small.toml");
    for (set, key) in [
        (
            "controller.avoidance.neighbours=0",
            "controller.avoidance.neighbours",
        ),
        (
            "controller.avoidance.enabled=maybe",
            "`--set controller.avoidance.enabled=maybe`: invalid type",
        ),
    ] {
        let out = dir.join("never");
        refused(
            &[
                os("run"),
                scenario.as_os_str(),
                os("--set"),
                os(set),
                os("--out"),
                out.as_os_str(),
            ],
            key,
        );
        assert!(!out.exists(), "{set}: an output folder was created");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file with `pipeline = true` is lockstep-only: `fleet run --mode realtime` and
/// `fleet stress` refuse it up front naming `timing.pipeline`, and the error's advice
/// (`--set timing.pipeline=false`) runs it.
#[test]
fn a_pipelined_file_is_refused_in_realtime_and_the_advice_works() {
    let dir = scratch("pipeline-file-realtime");
    let file = park_small_with(&dir, "pipelined.toml", "[timing]\npipeline = true\n");
    let out = dir.join("never");
    let err = refused(
        &[
            os("run"),
            file.as_os_str(),
            os("--mode"),
            os("realtime"),
            os("--out"),
            out.as_os_str(),
        ],
        "timing.pipeline",
    );
    assert!(err.contains("--set timing.pipeline=false"), "{err}");
    assert!(!out.exists(), "an output folder was created");

    // fleet stress refuses it before any size runs, instead of "did not run" for each.
    let stress_out = dir.join("stress");
    let err = refused(
        &[
            os("stress"),
            file.as_os_str(),
            os("--robots"),
            os("4"),
            os("--seconds"),
            os("1"),
            os("--out"),
            stress_out.as_os_str(),
        ],
        "timing.pipeline",
    );
    assert!(!err.contains("did not run"), "{err}");
    assert!(
        !stress_out.exists(),
        "stress started: {}",
        stress_out.display()
    );

    // The advice works.
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(&file)
        .args([
            "--mode",
            "realtime",
            "--set",
            "timing.pipeline=false",
            "--set",
            "scenario.duration=1",
            "--no-plot",
            "--out",
        ])
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(60));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["mode"], "realtime");
    assert_eq!(summary["pipeline"], false);
    assert_nothing_left(&run_id(&stdout));
    let _ = std::fs::remove_dir_all(&dir);
}
