//! `fleet stress`'s flags: each explained in `--help`, each bad value refused with exit 2
//! naming the flag, before any size runs (the end-to-end runs are in tests/tests/e2e/stress.rs).

use std::path::PathBuf;
use std::process::{Command, Output};

fn fleet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fleet"))
}

fn configs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

#[test]
fn stress_help_explains_the_ramp_and_controller_flags_and_the_exit_codes() {
    let out = fleet().args(["stress", "--help"]).output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "--start <N>",
        "The ramp's first fleet size",
        "[default: 1000]",
        "--max-robots <N>",
        "The ramp's cap",
        "[default: 64000]",
        "--controller <CMD ARGS>",
        "The controller program to stress",
        "--controller-bin <PATH>",
        "Exit codes",
    ] {
        assert!(help.contains(needle), "{needle:?} in:\n{help}");
    }
}

/// `fleet stress ARGS --out DIR`, with DIR a fresh folder under the temp dir that no refused
/// command may create.
fn stress(args: &[&str]) -> (Output, PathBuf) {
    let out = std::env::temp_dir().join(format!(
        "fleet-cli-stress-{}-{}",
        std::process::id(),
        args.join("_").replace(['/', ' ', '\''], "-")
    ));
    let _ = std::fs::remove_dir_all(&out);
    let output = fleet()
        .arg("stress")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    (output, out)
}

#[test]
fn bad_stress_flags_exit_2_naming_the_flag_before_anything_runs() {
    let groups = configs().join("groups.toml");
    let groups = groups.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--start", "0"],
            "'--start <N>': must be a fleet size in [1, 100000], got 0",
        ),
        (
            &["--start=-3"],
            "'--start <N>': `-3` is not a number of robots",
        ),
        (&["--start", "many"], "`many` is not a number of robots"),
        (
            &["--max-robots", "0"],
            "'--max-robots <N>': must be a fleet size in [1, 100000]",
        ),
        (&["--max-robots", "100001"], "got 100001"),
        (
            &["--start", "5000", "--max-robots", "2000"],
            "--start 5000 is above --max-robots 2000",
        ),
        // Above the default cap: says which cap.
        (
            &["--start", "70000"],
            "--start 70000 is above --max-robots 64000",
        ),
        (
            &["--robots", "10", "--start", "5"],
            "'--robots <N,N,...>' cannot be used with '--start <N>'",
        ),
        (
            &["--robots", "10", "--max-robots", "5"],
            "cannot be used with '--max-robots <N>'",
        ),
        (
            &["--robots", "10,0"],
            "--robots: fleet sizes must be at least 1",
        ),
        (
            &["--controller", "/no/such/ctl --x"],
            "--controller /no/such/ctl --x: /no/such/ctl: no such file",
        ),
        (
            &["--controller", "python3 'open"],
            "--controller python3 'open: cannot split it",
        ),
        (
            &["--controller", "no-such-program-x9"],
            "is not a program found in PATH",
        ),
        (
            &["--controller-bin", "/no/such/ctl"],
            "--controller-bin /no/such/ctl: /no/such/ctl: no such file",
        ),
        (
            &["--controller", "builtin", "--controller-bin", "/bin/true"],
            "cannot be used with",
        ),
        // A scenario of groups names each group's program: --controller is refused there, as
        // by fleet run.
        (
            &[groups, "--controller", "builtin"],
            "--controller: the scenario has [[controllers]]",
        ),
    ];
    for (args, needle) in cases {
        let (output, out) = stress(args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {needle:?} in {stderr}");
        assert!(!out.exists(), "{args:?}: nothing made, nothing run");
    }
}
