//! The sim refuses command samples it cannot trust — another wire schema, another layout
//! fingerprint, another robot count, an answer to a tick it never published, the controller
//! in charge answering stale ticks — counts them, logs each epoch and reason once, and names
//! the newest refusal (epoch and reason) on every status report.

use std::process::{Command, Stdio};
use std::time::Duration;

use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::Refusal;
use fleet_tests::*;

/// Runs `rogue-publisher DOMAIN 8 MODE` until the sim's status names `epoch` refused for
/// `why`, then stops it.
fn refused_on_the_status(domain: &str, mode: &str, epoch: u32, why: Refusal) {
    let node = create_node(domain, &format!("test-refusals-{}", std::process::id())).unwrap();
    let sub = services::status_service(&node)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let mut rogue = Command::new(bin("rogue-publisher"))
        .args([domain, "8", mode])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut seen = (0, 0);
    let what = format!(
        "the status to name epoch {epoch} refused ({})",
        why.as_str()
    );
    wait_until(Duration::from_secs(30), &what, || {
        while let Ok(Some(sample)) = sub.receive() {
            seen = (sample.payload().refused_epoch, sample.payload().refusal);
        }
        seen == (epoch, why as u32)
    });
    unsafe { libc::kill(rogue.id() as i32, libc::SIGTERM) };
    rogue.wait().unwrap();
}

#[test]
fn refused_samples_are_named_on_the_status_counted_and_logged_once() {
    let dir = scratch("refusals");
    let out = dir.join("run");
    let (child, domain) = start_run(&config("tests/long-lockstep.toml"), &out, &[]);
    wait_for_tick(&domain, 20, Duration::from_secs(60));
    refused_on_the_status(&domain, "wrong-layout:7", 7, Refusal::Layout);
    refused_on_the_status(&domain, "wrong-schema:8", 8, Refusal::Schema);
    refused_on_the_status(&domain, "wrong-count:10", 10, Refusal::RobotCount);
    refused_on_the_status(&domain, "future-tick:9", 9, Refusal::FutureTick);
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 130, "{}", text(&output.stderr));

    let s = read_json(&out.join("summary.json"));
    let ignored = &s["samples_ignored"];
    for reason in ["layout", "schema", "robot_count", "future_tick"] {
        assert!(ignored[reason].as_u64().unwrap() > 0, "{reason}: {ignored}");
    }
    assert_eq!(
        s["watchdog_stops"], 0,
        "the refused samples disturbed the run"
    );
    let log = std::fs::read_to_string(out.join("sim.log")).unwrap();
    for epoch in [7, 8, 9, 10] {
        let said = format!("refusing the command samples of epoch {epoch}:");
        assert_eq!(
            log.matches(&said).count(),
            1,
            "logged once per epoch and reason:\n{log}"
        );
    }
    assert!(log.contains("another layout fingerprint"), "{log}");
    // The rogue was a process of the run's domain too: once it is gone, nothing is left.
    let cleaned = Command::new(bin("fleet"))
        .args(["clean", "--domain", &domain])
        .output()
        .unwrap();
    assert!(cleaned.status.success(), "{}", text(&cleaned.stderr));
    assert_nothing_left(&domain);
}

/// A controller of another layout at start: the sim names the refusal when its startup
/// timeout ends, not "did not answer the first state".
#[test]
fn a_first_controller_of_another_layout_is_named_when_the_sim_gives_up() {
    let dir = scratch("refused-start");
    let domain = format!("refused-start-{}", std::process::id());
    let mut sim = Command::new(bin("fleet-sim"));
    sim.arg("--scenario")
        .arg(config("tests/park-small.toml"))
        .args(["--domain", &domain, "--startup-timeout", "3"])
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let sim = sim.spawn().unwrap();
    let mut rogue = Command::new(bin("rogue-publisher"))
        .args([domain.as_str(), "4", "wrong-layout:1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let output = wait_with_watchdog(sim, Duration::from_secs(60));
    unsafe { libc::kill(rogue.id() as i32, libc::SIGTERM) };
    rogue.wait().unwrap();
    let stderr = text(&output.stderr);
    assert_eq!(code(output.status), 1, "{stderr}");
    assert!(
        stderr.contains(
            "the controller of epoch 1 was refused: its samples carry another layout fingerprint"
        ),
        "{stderr}"
    );
    let cleaned = Command::new(bin("fleet"))
        .args(["clean", "--domain", &domain])
        .output()
        .unwrap();
    assert!(cleaned.status.success(), "{}", text(&cleaned.stderr));
    assert_nothing_left(&domain);
}

/// A controller in charge that answers ticks behind the state out (ones it answered already)
/// is refused at once for stale ticks, not left to the watchdog ("stopped answering").
#[test]
fn the_controller_in_charge_answering_stale_ticks_is_refused_at_once() {
    let dir = scratch("refused-stale");
    let domain = format!("refused-stale-{}", std::process::id());
    let mut sim = Command::new(bin("fleet-sim"));
    sim.arg("--scenario")
        .arg(config("tests/long-lockstep.toml"))
        .args(["--domain", &domain])
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let sim = sim.spawn().unwrap();
    let node = create_node(&domain, &format!("test-stale-{}", std::process::id())).unwrap();
    let sub = services::status_service(&node)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let mut rogue = Command::new(bin("rogue-publisher"))
        .args([domain.as_str(), "8", "stale-tick:1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Named while the sim still waits for the answer (lockstep-timeout is 5 s): no watchdog.
    let mut seen = (0, 0, 0);
    wait_until(Duration::from_secs(60), "the stale-tick refusal", || {
        while let Ok(Some(sample)) = sub.receive() {
            let s = sample.payload();
            seen = (s.refused_epoch, s.refusal, s.watchdog_stops);
        }
        (seen.0, seen.1) == (1, Refusal::StaleTick as u32)
    });
    assert_eq!(seen.2, 0, "named before the watchdog stopped anything");
    unsafe { libc::kill(rogue.id() as i32, libc::SIGTERM) };
    rogue.wait().unwrap();
    unsafe { libc::kill(sim.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(sim, Duration::from_secs(60));
    let stderr = text(&output.stderr);
    assert!(
        stderr.contains("it answers stale ticks"),
        "the sim's log names it:\n{stderr}"
    );
    drop(sub);
    drop(node);
    let cleaned = Command::new(bin("fleet"))
        .args(["clean", "--domain", &domain])
        .output()
        .unwrap();
    assert!(cleaned.status.success(), "{}", text(&cleaned.stderr));
    assert_nothing_left(&domain);
}
