//! Numbers a scenario gives reach the physics engine's 32-bit floats, TOML's 64-bit integers
//! and f64: each is checked at load with exit 2 naming its key. A start heading of 1e39 passed
//! `fleet check` and made the run fail with a summary of nulls; a seed of 2^64 − 1 made every
//! controller exit 2; `--set …=1e309` was "invalid type: string".

use std::time::Duration;

use fleet_tests::*;

const SCENARIO: &str = r#"
[scenario]
duration = 2.0
[world]
size = [10.0, 10.0]
[[robots]]
start = [-2.0, 0.0, HEADING]
park = [2.0, 0.0, 0.0]
"#;

fn check(text: &str, args: &[&str]) -> (i32, String) {
    fleet_on("check", text, args)
}

/// `fleet COMMAND FILE ARGS…` of a scenario `text` (a run's results go to a scratch folder).
fn fleet_on(command: &str, text: &str, args: &[&str]) -> (i32, String) {
    let dir = scratch("f32-values");
    let file = write_scenario(&dir, "s.toml", text);
    let mut cmd = fleet();
    cmd.arg(command).arg(&file).args(args);
    if command == "run" {
        cmd.arg("--out").arg(dir.join("out"));
    }
    let out = run_with_watchdog(cmd, Duration::from_secs(20));
    (code(out.status), text_of(&out))
}

fn text_of(out: &std::process::Output) -> String {
    text(&out.stderr) + &text(&out.stdout)
}

#[test]
fn values_past_f32_are_refused_by_check_naming_the_key() {
    for heading in ["1e39", "1e300"] {
        let (code, err) = check(&SCENARIO.replace("HEADING", heading), &[]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("robots[0].start[2]"), "{err}");
    }
    let (code, err) = check(&SCENARIO.replace("HEADING", "0.5"), &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_seed_past_toml_integers_is_refused_at_load() {
    let text = SCENARIO.replace("HEADING", "0.0").replace(
        "duration = 2.0",
        "duration = 2.0\nseed = 18446744073709551615",
    );
    let (code, err) = check(&text, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("scenario.seed"), "{err}");
}

#[test]
fn a_set_number_past_f64_is_out_of_range() {
    let (code, err) = fleet_on(
        "run",
        &SCENARIO.replace("HEADING", "0.0"),
        &["--set", "controller.parking.k1=1e309"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("controller.parking.k1") && err.contains("out of range"),
        "{err}"
    );
    assert!(!err.contains("invalid type"), "{err}");
}
