//! Every file a user can point `fleet` at is read as the scenario is: a regular file, bounded,
//! never blocking. `fleet plot` on a folder whose `summary.json` or `trajectories.csv` is a
//! FIFO (it hung, deaf to SIGINT and SIGTERM) or a link to `/dev/zero` (it grew without end)
//! is refused at once with exit 2.

use std::path::Path;
use std::time::Duration;

use fleet_tests::*;

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid C string and a mode.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

fn plot_refused(dir: &Path, what: &str) {
    let mut cmd = fleet();
    cmd.arg("plot").arg(dir);
    // The watchdog: a blocked read would hang here.
    let out = run_with_watchdog(cmd, Duration::from_secs(30));
    let err = text(&out.stderr);
    assert_eq!(code(out.status), 2, "{err}");
    assert!(err.contains(what), "expected {what:?} in: {err}");
}

#[test]
fn fleet_plot_refuses_a_fifo_or_a_device_at_once() {
    let dir = scratch("plot-fifo");
    let out = dir.join("run");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out);
    run_to_success(cmd, "park-small", Duration::from_secs(120));

    // trajectories.csv a FIFO, then a link to /dev/zero; the summary is the run's.
    let csv = out.join("trajectories.csv");
    std::fs::remove_file(&csv).unwrap();
    mkfifo(&csv);
    plot_refused(&out, "trajectories.csv is a pipe (FIFO)");
    std::fs::remove_file(&csv).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &csv).unwrap();
    plot_refused(&out, "trajectories.csv is a character device");

    // summary.json the same.
    let summary = out.join("summary.json");
    std::fs::remove_file(&summary).unwrap();
    mkfifo(&summary);
    plot_refused(&out, "summary.json is a pipe (FIFO)");
    std::fs::remove_file(&summary).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &summary).unwrap();
    plot_refused(&out, "summary.json is a character device");
}
