//! The controller runs as a program with the standard arguments (and this test makes `cargo
//! test` build the binary, which the end-to-end tests run).

#[test]
fn it_has_the_standard_arguments() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_example-controller"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        help.contains("--domain") && help.contains("--epoch"),
        "{help}"
    );
}
