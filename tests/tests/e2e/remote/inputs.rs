//! A remote run's and a join's inputs are the user's: a `--zenoh-config` that is a FIFO (it
//! blocked forever, deaf to SIGTERM, leaving the registry record and the secret) or
//! `/dev/zero` (it grew by 1.5 GB/s) is refused at once, a bad one and a `--listen` address in
//! use are exit 2 like every bad input, and `FLEET_REGISTRY` must be an absolute path to a
//! folder nobody else can replace.

use std::os::unix::fs::PermissionsExt;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

use fleet_tests::*;

use super::{assert_secret_gone, free_endpoint, join, scenario};

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid C string and a mode.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

/// Exit 2 with `what` in stderr, under a watchdog (a blocked read would hang here).
fn refused(cmd: Command, what: &str) -> String {
    let out = run_with_watchdog(cmd, Duration::from_secs(30));
    let err = text(&out.stderr);
    assert_eq!(code(out.status), 2, "{err}");
    assert!(err.contains(what), "expected {what:?} in: {err}");
    assert!(
        !err.contains(".cargo/registry"),
        "a build path shown: {err}"
    );
    err
}

#[test]
fn a_zenoh_config_that_is_a_fifo_a_device_or_bad_is_refused_by_run_and_join() {
    let dir = scratch("zconfig-inputs");
    let fifo = dir.join("z.json5");
    mkfifo(&fifo);
    let bad = dir.join("bad.json5");
    std::fs::write(&bad, "{ mode: 42, not json").unwrap();
    let cases = [
        (fifo.as_path(), "a pipe (FIFO)"),
        (Path::new("/dev/zero"), "a character device"),
        (bad.as_path(), "bad.json5"),
    ];
    for (file, what) in cases {
        let out = dir.join(format!(
            "run-{}",
            file.file_name().unwrap().to_string_lossy()
        ));
        let mut run = fleet();
        run.arg("run")
            .arg(scenario(&dir, "remote"))
            .arg("--out")
            .arg(&out)
            .arg("--zenoh-config")
            .arg(file);
        let err = refused(run, what);
        assert!(err.contains("zenoh") || err.contains("Zenoh"), "{err}");
        assert!(domain_of(&out).is_none(), "no registry record stays");
        let mut j = join(&free_endpoint(), &dir.join("join"), &["--timeout", "2"]);
        j.arg("--zenoh-config").arg(file);
        refused(j, what);
    }
}

#[test]
fn a_listen_port_in_use_is_bad_input() {
    let dir = scratch("listen-in-use");
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", taken.local_addr().unwrap().port());
    let out = dir.join("run");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args(["--listen", &endpoint]);
    let output = run_with_watchdog(run, Duration::from_secs(60));
    let err = text(&output.stderr);
    assert_eq!(code(output.status), 2, "{err}");
    assert!(err.contains(&format!("--listen {endpoint}")), "{err}");
    assert!(
        !err.contains(".cargo/registry"),
        "a build path shown: {err}"
    );
    let id = run_id(&text(&output.stdout));
    assert_secret_gone(&id);
    assert_nothing_left(&id);
}

#[test]
fn fleet_registry_must_be_an_absolute_private_folder() {
    let dir = scratch("registry-env");
    let list = |registry: &Path| {
        let mut cmd = fleet();
        cmd.arg("list").env("FLEET_REGISTRY", registry);
        cmd
    };
    refused(
        list(Path::new("relative/registry")),
        "must be an absolute path",
    );
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    refused(list(&file), "cannot create the run registry");
    let open = dir.join("open");
    std::fs::create_dir(&open).unwrap();
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
    refused(
        list(&open.join("registry")),
        "which anyone can write (mode 777, no sticky bit)",
    );
    assert!(!open.join("registry").exists(), "nothing made under it");
}

#[test]
fn a_joins_folder_others_can_write_is_refused_before_connecting() {
    let dir = scratch("join-out-shared");
    let secret = dir.join("secret");
    std::fs::write(&secret, "ab".repeat(32)).unwrap();
    std::fs::set_permissions(&secret, std::fs::Permissions::from_mode(0o600)).unwrap();
    let out = dir.join("join");
    std::fs::create_dir(&out).unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o777)).unwrap();
    let j = join(
        &free_endpoint(),
        &out,
        &["--secret-file", secret.to_str().unwrap(), "--timeout", "2"],
    );
    refused(j, "can be written by others (mode 777)");
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        0,
        "nothing written"
    );
}
