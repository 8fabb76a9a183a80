//! Who writes which field of `summary.json`: the sim every field it measured (also when it
//! runs alone), among them its own physics time and the controller's own time per tick; the
//! manager only what it alone knows.

use std::time::Duration;

use fleet_tests::*;

fn measured(s: &serde_json::Value, field: &str) -> f64 {
    s[field]["p50"]
        .as_f64()
        .unwrap_or_else(|| panic!("{field}: {s:#}"))
}

#[test]
fn the_sim_alone_writes_what_it_measured_and_none_of_the_managers_fields() {
    let dir = scratch("summary-sim-alone");
    let domain = format!("summary-alone-{}", std::process::id());
    let scenario = config("tests/park-small.toml");
    let mut sim = std::process::Command::new(bin("fleet-sim"));
    sim.arg("--scenario")
        .arg(&scenario)
        .args(["--domain", &domain])
        .arg("--out")
        .arg(dir.join("out"));
    let sim = {
        use std::os::unix::process::CommandExt;
        sim.stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .process_group(0)
            .spawn()
            .unwrap()
    };
    let mut ctl = std::process::Command::new(bin("fleet-controller"));
    ctl.arg("--scenario")
        .arg(&scenario)
        .args(["--domain", &domain]);
    let ctl_out = run_with_watchdog(ctl, Duration::from_secs(120));
    let sim_out = wait_with_watchdog(sim, Duration::from_secs(120));
    assert_eq!(code(sim_out.status), 0, "{}", text(&sim_out.stderr));
    assert_eq!(code(ctl_out.status), 0, "{}", text(&ctl_out.stderr));
    assert_nothing_left(&domain);
    let s = read_json(&dir.join("out/summary.json"));
    assert!(measured(&s, "sim_us") > 0.0, "{s:#}");
    assert!(
        measured(&s, "controller_us") > 0.0,
        "the built-in controller says its time: {s:#}"
    );
    for managers in ["controller_restarts", "resources"] {
        assert!(
            s.get(managers).is_none(),
            "{managers} is the manager's: {s:#}"
        );
    }
}

#[test]
fn under_fleet_run_the_manager_adds_its_fields_and_the_report_shows_the_times() {
    let dir = scratch("summary-managed");
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&stdout));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["controller_restarts"], 0, "{s:#}");
    assert!(s["resources"].is_object(), "{s:#}");
    assert!(measured(&s, "sim_us") > 0.0, "{s:#}");
    assert!(measured(&s, "controller_us") > 0.0, "{s:#}");
    assert!(
        stdout.contains("per tick: sim p50") && stdout.contains("controller p50"),
        "{stdout}"
    );
}
