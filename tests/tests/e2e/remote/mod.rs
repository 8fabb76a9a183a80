//! A group on another host, over Zenoh, with both "hosts" on 127.0.0.1: `fleet run` with a
//! remote group listens (its bridge), `fleet join` runs the group's controller in a domain of
//! its own; what crosses is the run's state and the group's commands. The tests: joins and
//! their secret (`joins`), swaps and a hung controller of a remote group (`swaps`), slow and
//! lost links (`links`).

mod inputs;
mod joins;
mod links;
mod swaps;

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(120);

fn scenario(dir: &Path, host: &str) -> std::path::PathBuf {
    scenario_with(dir, host, "")
}

/// The scenario with `extra` TOML after it (`[[events]]`), in a file of its own.
fn scenario_with(dir: &Path, host: &str, extra: &str) -> std::path::PathBuf {
    let file = match extra {
        "" => format!("remote-{host}.toml"),
        _ => format!("remote-{host}-extra.toml"),
    };
    write_scenario(
        dir,
        &file,
        &format!(
            r#"
[scenario]
name = "remote-{host}"
seed = 5
duration = 6.0

[world]
size = [16.0, 16.0]

[fleet]
count = 8
goals = "ordered"
goal-heading = 0.0
spacing = 1.6
start-region = [-7.5, -4.0, -1.5, 4.0]
goal-region = [1.5, -4.0, 7.5, 4.0]

[[controllers]]
name = "home"
robots = "rest"

[[controllers]]
name = "away"
robots = ["0-3"]
host = "{host}"
{extra}
"#
        ),
    )
}

/// A port nothing listens on now (bound, then let go).
fn free_endpoint() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("tcp/127.0.0.1:{}", l.local_addr().unwrap().port())
}

fn start(mut cmd: Command) -> Child {
    cmd.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap()
}

fn join(endpoint: &str, out: &Path, extra: &[&str]) -> Command {
    let mut cmd = fleet();
    cmd.args(["join", "--connect", endpoint, "--group", "away", "--out"])
        .arg(out)
        .args(extra);
    cmd
}

/// The join's own domain, as it printed it.
fn join_domain(stdout: &str) -> String {
    stdout
        .split("its domain here: ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .unwrap_or_else(|| panic!("no join domain in:\n{stdout}"))
        .to_owned()
}

fn assert_secret_gone(run: &str) {
    let dir = fleet_protocol::registry::registry_dir();
    for ext in ["secret", "zenoh-users", "listen"] {
        let f = dir.join(format!("{run}.{ext}"));
        assert!(!f.exists(), "{} left behind", f.display());
    }
}

/// The summary's group named `name`.
fn group_of(summary: &serde_json::Value, name: &str) -> serde_json::Value {
    summary["groups"]
        .as_array()
        .and_then(|g| g.iter().find(|g| g["name"] == name))
        .cloned()
        .unwrap_or_else(|| panic!("no group {name:?} in {summary}"))
}

/// `fleet run` of the remote scenario in realtime for `seconds` simulated seconds, results in
/// `out`, its bridge listening on `endpoint`.
fn realtime_run(dir: &Path, out: &Path, endpoint: &str, seconds: u32) -> Command {
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(dir, "remote"))
        .arg("--out")
        .arg(out)
        .args(["--no-plot", "--mode", "realtime", "--set"])
        .arg(format!("scenario.duration={seconds}"))
        .args(["--listen", endpoint]);
    run
}

/// Waits for the run writing to `out` to register and to write its secret: its id and the
/// secret file.
fn record_and_secret(out: &Path) -> (String, std::path::PathBuf) {
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(out).is_some()
    });
    let id = domain_of(out).unwrap();
    let secret = fleet_protocol::registry::registry_dir().join(format!("{id}.secret"));
    assert!(
        wait_for_file(&secret, Duration::from_secs(30)),
        "no secret file"
    );
    (id, secret)
}
