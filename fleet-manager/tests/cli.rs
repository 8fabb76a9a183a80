//! `fleet`'s command line itself (this file also makes cargo build the binaries that the
//! end-to-end tests in tests/ drive).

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
