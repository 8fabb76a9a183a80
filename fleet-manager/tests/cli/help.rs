//! `fleet`'s command line itself.

use std::process::Command;

fn fleet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fleet"))
}

#[test]
fn help_explains_the_subcommands_and_exit_codes() {
    let out = fleet().arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    for word in ["run", "check"] {
        assert!(help.contains(word), "{help}");
    }
    let out = fleet().args(["run", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        help.contains("--robots") && help.contains("--mode") && help.contains("Exit codes"),
        "{help}"
    );
}

#[test]
fn an_unknown_subcommand_exits_2() {
    let out = fleet().arg("fly").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("fly"));
}

#[test]
fn the_sim_and_controller_subcommands_are_hidden_and_behave_as_the_programs() {
    let out = fleet().arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        !help.contains("__sim") && !help.contains("__controller"),
        "{help}"
    );
    // The same arguments, help and exit codes as fleet-sim and fleet-controller.
    for (sub, name, flag) in [
        ("__sim", "fleet-sim", "--record-every"),
        ("__controller", "fleet-controller", "--epoch"),
    ] {
        let out = fleet().args([sub, "--help"]).output().unwrap();
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success() && help.contains(flag), "{sub}: {help}");
        assert!(help.contains(&format!("Usage: {name}")), "{sub}: {help}");
        let out = fleet()
            .args([sub, "--scenario", "/nonexistent.toml", "--domain", "ok"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{sub}: {err}");
        assert!(err.contains(&format!("{name}: error")) && err.contains("/nonexistent.toml"));
        let out = fleet()
            .args([sub, "--scenario", "x.toml", "--domain", "a/b"])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{sub}: a bad --domain is bad input"
        );
    }
}
