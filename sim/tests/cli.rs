//! `fleet-sim`'s command line (and: cargo builds the binary for the end-to-end tests).

use std::process::Command;

#[test]
fn refuses_a_bad_domain_and_a_missing_scenario() {
    let sim = env!("CARGO_BIN_EXE_fleet-sim");
    let out = Command::new(sim)
        .args(["--scenario", "x.toml", "--domain", "a/b"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "a bad --domain is bad input");
    assert!(String::from_utf8_lossy(&out.stderr).contains("--domain"));
    let out = Command::new(sim)
        .args(["--scenario", "/nonexistent.toml", "--domain", "ok"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.toml"));
    let out = Command::new(sim).arg("--help").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("--record-every"));
}
