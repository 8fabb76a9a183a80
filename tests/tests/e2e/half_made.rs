//! A process killed while iceoryx2 was making one of its shared-memory storages leaves it
//! zero-sized, and iceoryx2 0.10 then waits forever for it to be sized when a cleanup opens it.
//! The manager bounds that cleanup: `fleet clean` (and a run's own cleanup, and a restart's
//! dead-node cleanup, which use the same bounded function) finishes and leaves nothing.

use std::fs;
use std::process::{Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

/// The domain's storages in /dev/shm whose names end with `suffix`.
fn storages(domain: &str, suffix: &str) -> Vec<std::path::PathBuf> {
    let prefix = fleet_protocol::domain::domain_prefix(domain);
    fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with(&prefix) && name.ends_with(suffix)
        })
        .collect()
}

#[test]
fn a_storage_left_half_made_by_a_killed_process_does_not_hang_the_cleanup() {
    let domain = format!("half-made-{}", std::process::id());
    // A process of the domain that makes services (their dynamic storages), killed.
    let mut rogue = Command::new(bin("rogue-publisher"))
        .args([domain.as_str(), "4"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_until(Duration::from_secs(20), "the publisher's storages", || {
        storages(&domain, ".dynamic").len() >= 2
    });
    std::thread::sleep(Duration::from_millis(300));
    rogue.kill().unwrap();
    rogue.wait().unwrap();
    // What a kill between creating a storage and sizing it leaves: zero-sized storages.
    for path in storages(&domain, ".dynamic") {
        fs::File::options()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(0)
            .unwrap();
    }

    // Run under `timeout`, whose command line names the domain too: a program waiting for
    // `fleet clean` is not a user of the domain.
    let mut cmd = Command::new("timeout");
    cmd.arg("90")
        .arg(bin("fleet"))
        .args(["clean", "--domain", domain.as_str()])
        .stdin(Stdio::null());
    let out = run_with_watchdog(cmd, Duration::from_secs(120));
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(code(out.status), 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(
        stdout.contains(&format!("cleaned domain {domain}")),
        "{stdout}"
    );
    assert!(
        stderr.contains("dead-node cleanup did not finish"),
        "the bounded cleanup says it gave up: {stderr}"
    );
    assert_nothing_left(&domain);
}
