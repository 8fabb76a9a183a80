//! `fleet-controller`'s command line (and: cargo builds the binary for the end-to-end tests).

use std::process::Command;

#[test]
fn refuses_a_bad_domain_and_a_missing_scenario() {
    let ctl = env!("CARGO_BIN_EXE_fleet-controller");
    let out = Command::new(ctl)
        .args(["--scenario", "x.toml", "--domain", "has space"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "a bad --domain is bad input");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--domain"));
    let out = Command::new(ctl)
        .args(["--scenario", "/nonexistent.toml", "--domain", "ok"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = Command::new(ctl).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for word in [
        "--epoch",
        "--group <NAME>",
        "FLEET_GROUP",
        "[[controllers]]",
    ] {
        assert!(help.contains(word), "--help lacks {word}: {help}");
    }
}
