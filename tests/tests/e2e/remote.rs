//! A group on another host, over Zenoh, with both "hosts" on 127.0.0.1: `fleet run` with a
//! remote group listens (its bridge), `fleet join` runs the group's controller in a domain of
//! its own; what crosses is the run's state and the group's commands.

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

/// A remote group drives its robots exactly as the same group run locally: lockstep through
/// the bridge is byte-identical; the run and the join leave nothing behind.
#[test]
fn a_remote_group_drives_byte_identical_to_the_same_group_run_locally() {
    let dir = scratch("remote-identical");
    let local_out = dir.join("local");
    let mut local = fleet();
    local
        .arg("run")
        .arg(scenario(&dir, "local"))
        .arg("--out")
        .arg(&local_out)
        .arg("--no-plot");
    run_to_success(local, "the local run", LIMIT);

    let endpoint = free_endpoint();
    let remote_out = dir.join("remote");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .args(["--out"])
        .arg(&remote_out)
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let joined = run_with_watchdog(join(&endpoint, &dir.join("join"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(
        code(joined.status),
        0,
        "join:\n{join_out}\n{}",
        text(&joined.stderr)
    );
    assert!(
        run_out.contains(&format!("listen on {endpoint}")),
        "{run_out}"
    );
    let a = std::fs::read(local_out.join("trajectories.csv")).unwrap();
    let b = std::fs::read(remote_out.join("trajectories.csv")).unwrap();
    assert!(
        a == b,
        "the remote group's trajectories differ from the local group's"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// A secret file that others may read is refused (exit 2) before anything connects.
#[test]
fn a_secret_file_others_may_read_is_refused_before_connecting() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("remote-secret-mode");
    let secret = dir.join("secret");
    std::fs::write(&secret, "ab".repeat(32)).unwrap();
    std::fs::set_permissions(&secret, std::fs::Permissions::from_mode(0o644)).unwrap();
    let out = run_with_watchdog(
        join(
            &free_endpoint(),
            &dir.join("join"),
            &["--secret-file", secret.to_str().unwrap()],
        ),
        LIMIT,
    );
    let err = text(&out.stderr);
    assert_eq!(code(out.status), 2, "{err}");
    assert!(
        err.contains("may be read by others") && err.contains("chmod 600"),
        "{err}"
    );
}

/// No join within the startup timeout: the run fails (exit 1) naming the remote group, and
/// leaves nothing behind (its secret files neither).
#[test]
fn a_remote_group_that_never_joins_fails_the_run_naming_it() {
    let dir = scratch("remote-nobody");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(dir.join("out"))
        .args([
            "--no-plot",
            "--startup-timeout",
            "3",
            "--listen",
            &free_endpoint(),
        ]);
    let out = run_with_watchdog(run, LIMIT);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(code(out.status), 1, "{stdout}\n{stderr}");
    assert!(stderr.contains("\"away\""), "the group is named:\n{stderr}");
    let id = run_id(&stdout);
    assert_nothing_left(&id);
    assert_secret_gone(&id);
}

/// A join with a wrong secret is refused (exit 1) and gets nothing; the run goes on and
/// completes with the right join.
#[test]
fn a_join_with_a_wrong_secret_is_refused_and_the_run_completes_with_the_right_one() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("remote-wrong-secret");
    let wrong = dir.join("wrong");
    std::fs::write(&wrong, "cd".repeat(32)).unwrap();
    std::fs::set_permissions(&wrong, std::fs::Permissions::from_mode(0o600)).unwrap();
    let endpoint = free_endpoint();
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let secret = wrong.to_str().unwrap();
    let bad = join(
        &endpoint,
        &dir.join("bad"),
        &["--secret-file", secret, "--timeout", "3"],
    );
    let refused = run_with_watchdog(bad, LIMIT);
    let err = text(&refused.stderr);
    assert_eq!(code(refused.status), 1, "{err}");
    assert!(err.contains("refused"), "{err}");
    let joined = run_with_watchdog(join(&endpoint, &dir.join("good"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let run_out = text(&run.stdout);
    assert_eq!(code(run.status), 0, "{run_out}\n{}", text(&run.stderr));
    assert_eq!(code(joined.status), 0, "{}", text(&joined.stderr));
    let summary = read_json(&dir.join("out").join("summary.json"));
    let away = summary["groups"]
        .as_array()
        .and_then(|g| g.iter().find(|g| g["name"] == "away"))
        .cloned()
        .unwrap_or_default();
    assert_eq!(away["restarts"], 0, "the refused join got no epoch: {away}");
    assert_eq!(
        away["epochs"],
        serde_json::json!([2]),
        "no epoch for the refused join: {away}"
    );
    let events = std::fs::read_to_string(dir.join("out").join("events.jsonl")).unwrap();
    let refused = events
        .lines()
        .filter(|l| l.contains("\"join-refused\""))
        .count();
    assert!(
        refused >= 1,
        "the refusal is counted in events.jsonl:\n{events}"
    );
    assert!(
        events.contains("UsrPwd"),
        "Zenoh's reason is kept:\n{events}"
    );
    // The run's results count it too; the right join is the group's only one.
    let counted = summary["joins_refused"].as_u64().unwrap_or_default();
    assert!(counted >= 1, "summary.json counts the refusal: {summary}");
    assert_eq!(
        (&away["remote"]["joins"], &away["remote"]["links_lost"]),
        (&serde_json::json!(1), &serde_json::json!(0)),
        "{away}"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&text(&joined.stdout)));
    assert_secret_gone(&id);
}

/// `fleet join` killed (SIGKILL) mid-run and started again: the group resumes under a new
/// epoch, counted as a restart; the other group kept driving; the run completes and nothing
/// is left (the killed join's domain is cleaned by the next join).
#[test]
fn a_killed_join_started_again_resumes_the_group_under_a_new_epoch() {
    let dir = scratch("remote-rejoin");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plot",
            "--mode",
            "realtime",
            "--set",
            "scenario.duration=8",
        ])
        .args(["--listen", &endpoint]);
    let run = start(run);
    let first = start(join(&endpoint, &dir.join("first"), &[]));
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let domain = domain_of(&out).unwrap();
    wait_for_tick(&domain, 50, Duration::from_secs(30));
    // SAFETY: kill takes plain integers; the pid is our own child's.
    unsafe { libc::kill(first.id() as i32, libc::SIGKILL) };
    let first = wait_with_watchdog(first, LIMIT);
    let first_domain = join_domain(&text(&first.stdout));
    let second = run_with_watchdog(join(&endpoint, &dir.join("second"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let run_out = text(&run.stdout);
    assert_eq!(code(run.status), 0, "{run_out}\n{}", text(&run.stderr));
    assert_eq!(code(second.status), 0, "{}", text(&second.stderr));
    let summary = read_json(&out.join("summary.json"));
    let groups = summary["groups"].as_array().unwrap();
    let away = groups.iter().find(|g| g["name"] == "away").unwrap();
    let home = groups.iter().find(|g| g["name"] == "home").unwrap();
    assert_eq!(away["restarts"], 1, "{away}");
    assert_eq!(home["restarts"], 0, "{home}");
    let epochs = away["epochs"].as_array().cloned().unwrap_or_default();
    assert!(epochs.len() >= 2, "a new epoch for the group: {away}");
    // The results say so: two joins, one lost link, each join's host.
    assert_eq!(away["remote"]["joins"], 2, "{away}");
    assert_eq!(away["remote"]["links_lost"], 1, "{away}");
    assert_eq!(
        away["remote"]["hosts"].as_array().map(Vec::len),
        Some(2),
        "{away}"
    );
    assert!(
        home.get("remote").is_none(),
        "a local group has none: {home}"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&first_domain);
    assert_nothing_left(&join_domain(&text(&second.stdout)));
    assert_secret_gone(&id);
}

/// A TCP relay on loopback that holds every chunk `delay`, and every `spike_every`-th chunk
/// `spike` more, before passing it on, in order, both ways: a slow, jittery link between the
/// join and the bridge (no root, no netem needed). It ends with its connections.
fn delaying_relay(upstream: String, delay: Duration, spike_every: u64, spike: Duration) -> String {
    use std::io::{Read, Write};
    use std::net::{TcpListener, TcpStream};
    use std::time::Instant;
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("tcp/{}", listener.local_addr().unwrap());
    let pump = move |mut from: TcpStream, mut to: TcpStream| {
        let (tx, rx) = std::sync::mpsc::channel::<(Instant, Vec<u8>)>();
        std::thread::spawn(move || {
            for (due, chunk) in rx {
                std::thread::sleep(due.saturating_duration_since(Instant::now()));
                if to.write_all(&chunk).is_err() {
                    break;
                }
            }
            let _ = to.shutdown(std::net::Shutdown::Both);
        });
        std::thread::spawn(move || {
            let mut buf = vec![0u8; 1 << 16];
            let mut chunks = 0u64;
            while let Ok(n) = from.read(&mut buf) {
                chunks += 1;
                let extra = if chunks.is_multiple_of(spike_every) {
                    spike
                } else {
                    Duration::ZERO
                };
                let due = Instant::now() + delay + extra;
                if n == 0 || tx.send((due, buf[..n].to_vec())).is_err() {
                    break;
                }
            }
        });
    };
    std::thread::spawn(move || {
        for client in listener.incoming().flatten() {
            let Ok(server) = TcpStream::connect(upstream.trim_start_matches("tcp/")) else {
                continue;
            };
            let _ = client.set_nodelay(true);
            let _ = server.set_nodelay(true);
            pump(client.try_clone().unwrap(), server.try_clone().unwrap());
            pump(server, client);
        }
    });
    endpoint
}

/// In realtime at 50 Hz (a tick every 20 ms) behind a link that holds each chunk 5 ms each way
/// and every 25th 30 ms more, the remote group's answers to those ticks come late: its deadline
/// misses are counted, its robots are not starved for the command timeout (100 ms), and the
/// run completes (nothing stuck, nothing left).
#[test]
fn a_slow_link_counts_the_remote_groups_misses_and_the_run_completes() {
    let dir = scratch("remote-slow");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plot",
            "--mode",
            "realtime",
            "--set",
            "scenario.duration=4",
        ])
        .args(["--listen", &endpoint]);
    let run = start(run);
    let relay = delaying_relay(
        endpoint,
        Duration::from_millis(5),
        25,
        Duration::from_millis(30),
    );
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let id = domain_of(&out).unwrap();
    let secret = fleet_protocol::registry::registry_dir().join(format!("{id}.secret"));
    assert!(
        wait_for_file(&secret, Duration::from_secs(30)),
        "no secret file"
    );
    let joined = run_with_watchdog(
        join(
            &relay,
            &dir.join("join"),
            &["--secret-file", secret.to_str().unwrap()],
        ),
        LIMIT,
    );
    let run = wait_with_watchdog(run, LIMIT);
    let run_out = text(&run.stdout);
    assert_eq!(code(run.status), 0, "{run_out}\n{}", text(&run.stderr));
    assert_eq!(code(joined.status), 0, "{}", text(&joined.stderr));
    let summary = read_json(&out.join("summary.json"));
    let away = summary["groups"]
        .as_array()
        .and_then(|g| g.iter().find(|g| g["name"] == "away"))
        .cloned()
        .unwrap();
    assert!(away["deadline_misses"].as_u64().unwrap() > 0, "{away}");
    assert_eq!(
        away["restarts"], 0,
        "a slow link is not a hung controller: {away}"
    );
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&text(&joined.stdout)));
    assert_secret_gone(&id);
}

/// Two runs with remote groups side by side: each listens on its own port with its own
/// secret; a join with run A's secret at run B's endpoint is refused; each run completes with
/// its own join, and neither leaves anything behind.
#[test]
fn two_runs_side_by_side_keep_their_joins_apart() {
    let dir = scratch("remote-two-runs");
    let (a_end, b_end) = (free_endpoint(), free_endpoint());
    let start_run = |name: &str, endpoint: &str| {
        let mut run = fleet();
        run.arg("run")
            .arg(scenario(&dir, "remote"))
            .arg("--out")
            .arg(dir.join(name))
            .args(["--no-plot", "--listen", endpoint]);
        start(run)
    };
    let (a, b) = (start_run("a", &a_end), start_run("b", &b_end));
    wait_until(Duration::from_secs(30), "both runs' records", || {
        domain_of(&dir.join("a")).is_some() && domain_of(&dir.join("b")).is_some()
    });
    let a_id = domain_of(&dir.join("a")).unwrap();
    let a_secret = fleet_protocol::registry::registry_dir().join(format!("{a_id}.secret"));
    assert!(
        wait_for_file(&a_secret, Duration::from_secs(30)),
        "no secret of run A"
    );
    let secret = a_secret.to_str().unwrap();
    let crossed = run_with_watchdog(
        join(
            &b_end,
            &dir.join("crossed"),
            &["--secret-file", secret, "--timeout", "3"],
        ),
        LIMIT,
    );
    assert_eq!(code(crossed.status), 1, "{}", text(&crossed.stderr));
    let join_a = start(join(&a_end, &dir.join("join-a"), &[]));
    let join_b = run_with_watchdog(join(&b_end, &dir.join("join-b"), &[]), LIMIT);
    let join_a = wait_with_watchdog(join_a, LIMIT);
    for (run, name) in [(a, "A"), (b, "B")] {
        let out = wait_with_watchdog(run, LIMIT);
        let stdout = text(&out.stdout);
        assert_eq!(
            code(out.status),
            0,
            "run {name}:\n{stdout}\n{}",
            text(&out.stderr)
        );
        let id = run_id(&stdout);
        assert_nothing_left(&id);
        assert_secret_gone(&id);
    }
    for joined in [join_a, join_b] {
        let stdout = text(&joined.stdout);
        assert_eq!(code(joined.status), 0, "{stdout}\n{}", text(&joined.stderr));
        assert_nothing_left(&join_domain(&stdout));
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

/// A scripted identical-settings swap of the remote group in lockstep: its join starts the
/// standby in its own domain beside the controller in charge, which hands over there and
/// exits 0 (the join goes on); the trajectories are byte-identical to the run without the
/// swap, the swap misses no tick, the group was never restarted.
#[test]
fn a_scripted_swap_of_a_remote_group_is_bumpless_and_byte_identical() {
    let dir = scratch("remote-scripted-swap");
    let plain_out = dir.join("plain");
    let mut plain = fleet();
    plain
        .arg("run")
        .arg(scenario(&dir, "local"))
        .arg("--out")
        .arg(&plain_out)
        .arg("--no-plot");
    run_to_success(plain, "the run without the swap", LIMIT);

    let endpoint = free_endpoint();
    let out = dir.join("swapped");
    let events = "[[events]]\nat = 2.0\nswap-controller = { group = \"away\", set = {} }";
    let mut run = fleet();
    run.arg("run")
        .arg(scenario_with(&dir, "remote", events))
        .arg("--out")
        .arg(&out)
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let joined = run_with_watchdog(join(&endpoint, &dir.join("join"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(
        code(joined.status),
        0,
        "join:\n{join_out}\n{}",
        text(&joined.stderr)
    );
    assert!(
        join_out.contains("epoch 2 handed over to epoch 3"),
        "the old controller handed over on the join's side:\n{join_out}"
    );
    let summary = read_json(&out.join("summary.json"));
    let swaps = summary["swaps"].as_array().cloned().unwrap_or_default();
    assert_eq!(swaps.len(), 1, "{summary:#}");
    assert_eq!(
        (
            swaps[0]["from_epoch"].as_u64(),
            swaps[0]["to_epoch"].as_u64()
        ),
        (Some(2), Some(3)),
        "{swaps:?}"
    );
    assert_eq!(swaps[0]["missed_ticks"], 0, "{swaps:?}");
    let away = group_of(&summary, "away");
    assert_eq!(away["restarts"], 0, "a swap is not a restart: {away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    let a = std::fs::read(plain_out.join("trajectories.csv")).unwrap();
    let b = std::fs::read(out.join("trajectories.csv")).unwrap();
    assert!(a == b, "the remote swap changed the trajectories");
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// `fleet swap RUN --group away --controller ./remote-ctl` of a live realtime run: the program
/// is found by the join on its host (relative to its folder, not fleet swap's); the manager
/// orders the standby from the join, activates it, the old one hands over on the join's side;
/// `fleet swap` says which epoch took charge, the swap record shows no missed tick, the join
/// exits 0 at the end.
#[test]
fn fleet_swap_of_a_remote_group_hands_over_on_the_joins_side() {
    let dir = scratch("remote-cli-swap");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plot",
            "--mode",
            "realtime",
            "--set",
            "scenario.duration=8",
        ])
        .args(["--listen", &endpoint]);
    let run = start(run);
    // The "remote host"'s folder holds the program the swap names (relative to it: only the
    // join can resolve it); the fixture is the built-in controller after the group's first
    // epoch.
    let host = dir.join("remote-host");
    std::fs::create_dir_all(&host).unwrap();
    std::os::unix::fs::symlink(bin("fixture-controller"), host.join("remote-ctl")).unwrap();
    let mut joining = join(&endpoint, &dir.join("join"), &[]);
    joining.current_dir(&host);
    let joined = start(joining);
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let domain = domain_of(&out).unwrap();
    wait_for_tick(&domain, 50, Duration::from_secs(30));
    let mut swap = fleet();
    swap.args([
        "swap",
        &domain,
        "--group",
        "away",
        "--set",
        "controller.parking.k1=0.9",
        "--controller",
        "./remote-ctl",
    ]);
    let swapped = run_with_watchdog(swap, LIMIT);
    let swap_out = text(&swapped.stdout);
    assert_eq!(
        code(swapped.status),
        0,
        "{swap_out}\n{}",
        text(&swapped.stderr)
    );
    assert!(swap_out.contains("epoch 3 is in charge"), "{swap_out}");
    let joined = wait_with_watchdog(joined, LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(
        code(joined.status),
        0,
        "join:\n{join_out}\n{}",
        text(&joined.stderr)
    );
    assert!(
        join_out.contains("epoch 2 handed over to epoch 3"),
        "{join_out}"
    );
    let summary = read_json(&out.join("summary.json"));
    let swaps = summary["swaps"].as_array().cloned().unwrap_or_default();
    assert_eq!(swaps.len(), 1, "{summary:#}");
    assert_eq!(swaps[0]["to_epoch"], 3, "{swaps:?}");
    assert_eq!(swaps[0]["missed_ticks"], 0, "{swaps:?}");
    assert_eq!(
        swaps[0]["to_program"],
        serde_json::json!(["./remote-ctl"]),
        "{swaps:?}"
    );
    let away = group_of(&summary, "away");
    assert_eq!(away["restarts"], 0, "{away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    // The standby ran with the swap's settings, written on the join's side.
    let frozen = std::fs::read_to_string(dir.join("join").join("scenario-e3.toml")).unwrap();
    assert!(frozen.contains("0.9"), "{frozen}");
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// A remote controller that hangs (alive, no command) is found by its join: no command from
/// it for a second while states arrive; the join kills it and reports the exit, the manager
/// restarts the group through the join under a new epoch (one restart), the other group is
/// untouched, the run and the join complete, nothing is left.
#[test]
fn a_hung_remote_controller_is_killed_by_its_join_and_restarted() {
    let dir = scratch("remote-hang");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plot",
            "--mode",
            "realtime",
            "--set",
            "scenario.duration=8",
        ])
        .args(["--listen", &endpoint]);
    let run = start(run);
    let fixture = bin("fixture-controller").display().to_string();
    let mut joining = join(&endpoint, &dir.join("join"), &["--controller", &fixture]);
    joining.env("FLEET_FIXTURE", "hang-after:40@away");
    let joined = run_with_watchdog(joining, LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    let join_err = text(&joined.stderr);
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(code(joined.status), 0, "join:\n{join_out}\n{join_err}");
    assert!(join_err.contains("killed as hung"), "{join_err}");
    let summary = read_json(&out.join("summary.json"));
    let away = group_of(&summary, "away");
    let home = group_of(&summary, "home");
    assert_eq!(away["restarts"], 1, "{away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    assert_eq!(home["restarts"], 0, "{home}");
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(
        events.contains("stopped answering") && events.contains("killed by its join"),
        "the manager says why:\n{events}"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// A plain TCP relay on loopback between a join and the bridge that the test can break (every
/// connection shut, the port let go) and start again on the same port: a lost link and its
/// return.
struct BreakableRelay {
    port: u16,
    upstream: String,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    conns: std::sync::Arc<std::sync::Mutex<Vec<std::net::TcpStream>>>,
    accept: Option<std::thread::JoinHandle<()>>,
}

impl BreakableRelay {
    fn start(upstream: &str, port: u16) -> Self {
        use std::sync::atomic::Ordering;
        let listener = std::net::TcpListener::bind(("127.0.0.1", port)).unwrap();
        listener.set_nonblocking(true).unwrap();
        let port = listener.local_addr().unwrap().port();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let conns = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let (s, c, up) = (stop.clone(), conns.clone(), upstream.to_owned());
        let accept = std::thread::spawn(move || {
            while !s.load(Ordering::Acquire) {
                let Ok((client, _)) = listener.accept() else {
                    std::thread::sleep(Duration::from_millis(10));
                    continue;
                };
                client.set_nonblocking(false).unwrap();
                let Ok(server) = std::net::TcpStream::connect(up.trim_start_matches("tcp/")) else {
                    continue;
                };
                for (mut from, mut to) in [
                    (client.try_clone().unwrap(), server.try_clone().unwrap()),
                    (server.try_clone().unwrap(), client.try_clone().unwrap()),
                ] {
                    std::thread::spawn(move || {
                        let _ = std::io::copy(&mut from, &mut to);
                        let _ = to.shutdown(std::net::Shutdown::Both);
                    });
                }
                c.lock().unwrap().extend([client, server]);
            }
        });
        Self {
            port,
            upstream: upstream.to_owned(),
            stop,
            conns,
            accept: Some(accept),
        }
    }

    fn endpoint(&self) -> String {
        format!("tcp/127.0.0.1:{}", self.port)
    }

    /// Shuts every connection and lets the port go.
    fn break_link(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Release);
        if let Some(t) = self.accept.take() {
            t.join().unwrap();
        }
        for c in self.conns.lock().unwrap().drain(..) {
            let _ = c.shutdown(std::net::Shutdown::Both);
        }
    }
}

impl Drop for BreakableRelay {
    fn drop(&mut self) {
        self.break_link();
    }
}

/// The link between the join and the run is lost (the relay between them is killed) and
/// comes back on the same port: the join stops its controller but stays, joins again, and
/// the group resumes under a new epoch, counted as a restart and a lost link; every robot is
/// done, the join exits 0 at the end, nothing is left.
#[test]
fn a_lost_link_that_comes_back_resumes_the_group_under_a_new_epoch() {
    let dir = scratch("remote-link-lost");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plot",
            "--mode",
            "realtime",
            "--set",
            "scenario.duration=30",
        ])
        .args(["--listen", &endpoint]);
    let run = start(run);
    let mut relay = BreakableRelay::start(&endpoint, 0);
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let id = domain_of(&out).unwrap();
    let secret = fleet_protocol::registry::registry_dir().join(format!("{id}.secret"));
    assert!(
        wait_for_file(&secret, Duration::from_secs(30)),
        "no secret file"
    );
    let joined = start(join(
        &relay.endpoint(),
        &dir.join("join"),
        &["--secret-file", secret.to_str().unwrap()],
    ));
    wait_for_tick(&id, 50, Duration::from_secs(30));
    relay.break_link();
    let events = out.join("events.jsonl");
    wait_until(
        Duration::from_secs(30),
        "the manager sees the link go",
        || std::fs::read_to_string(&events).is_ok_and(|e| e.contains("\"controller-failed\"")),
    );
    let relay = BreakableRelay::start(&relay.upstream, relay.port);
    let joined = wait_with_watchdog(joined, LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    drop(relay);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    let join_err = text(&joined.stderr);
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(code(joined.status), 0, "join:\n{join_out}\n{join_err}");
    assert!(
        join_err.contains("the link to the run is lost"),
        "{join_err}"
    );
    assert!(
        join_out.contains("joined run") && join_out.contains("again"),
        "{join_out}"
    );
    let summary = read_json(&out.join("summary.json"));
    let away = group_of(&summary, "away");
    assert_eq!(away["restarts"], 1, "{away}");
    assert_eq!(away["epochs"], serde_json::json!([2, 3]), "{away}");
    assert_eq!(away["remote"]["links_lost"], 1, "{away}");
    assert_eq!(group_of(&summary, "home")["restarts"], 0, "{summary:#}");
    assert_eq!(
        summary["all_done"], true,
        "every robot is done: {summary:#}"
    );
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// The link never comes back: the join stops its controller, tries for --give-up seconds,
/// then exits 1 saying so; nothing of the join is left.
#[test]
fn a_join_whose_link_never_comes_back_gives_up() {
    let dir = scratch("remote-give-up");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(&out)
        .args([
            "--no-plot",
            "--mode",
            "realtime",
            "--set",
            "scenario.duration=30",
        ])
        .args(["--listen", &endpoint]);
    let run = start(run);
    let mut relay = BreakableRelay::start(&endpoint, 0);
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let id = domain_of(&out).unwrap();
    let secret = fleet_protocol::registry::registry_dir().join(format!("{id}.secret"));
    assert!(
        wait_for_file(&secret, Duration::from_secs(30)),
        "no secret file"
    );
    let joined = start(join(
        &relay.endpoint(),
        &dir.join("join"),
        &["--secret-file", secret.to_str().unwrap(), "--give-up", "3"],
    ));
    wait_for_tick(&id, 50, Duration::from_secs(30));
    relay.break_link();
    let joined = wait_with_watchdog(joined, LIMIT);
    let (join_out, join_err) = (text(&joined.stdout), text(&joined.stderr));
    assert_eq!(code(joined.status), 1, "join:\n{join_out}\n{join_err}");
    assert!(
        join_err.contains("did not come back within 3 s (--give-up)"),
        "{join_err}"
    );
    assert_nothing_left(&join_domain(&join_out));
    // The run, its group down for good, is stopped.
    // SAFETY: kill takes plain integers; the pid is our own child's.
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    let run = wait_with_watchdog(run, LIMIT);
    assert_ne!(code(run.status), 0, "{}", text(&run.stderr));
    assert_nothing_left(&id);
    assert_secret_gone(&id);
}
