//! Slow and lost links between a join and the run, through TCP relays in the test.

use std::time::Duration;

use fleet_tests::*;

use super::*;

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
    let run = start(realtime_run(&dir, &out, &endpoint, 4));
    let relay = delaying_relay(
        endpoint,
        Duration::from_millis(5),
        25,
        Duration::from_millis(30),
    );
    let (id, secret) = record_and_secret(&out);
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

/// A realtime remote run of 30 s whose join (with `join_extra` flags) reaches it through a
/// [`BreakableRelay`], at the moment the relay breaks (after tick 50).
struct LinkBroken {
    out: std::path::PathBuf,
    id: String,
    run: Child,
    joined: Child,
    relay: BreakableRelay,
}

fn link_broken(name: &str, join_extra: &[&str]) -> LinkBroken {
    let dir = scratch(name);
    let endpoint = free_endpoint();
    let out = dir.join("out");
    // 60 simulated seconds where the fleet needs well under 30: the run stops when every robot is
    // done, and a loaded machine that delays the relayed commands (the watchdog then holds
    // the remote group's robots) still leaves them the time to finish.
    let run = start(realtime_run(&dir, &out, &endpoint, 60));
    let mut relay = BreakableRelay::start(&endpoint, 0);
    let (id, secret) = record_and_secret(&out);
    let mut flags = vec!["--secret-file", secret.to_str().unwrap()];
    flags.extend_from_slice(join_extra);
    let joined = start(join(&relay.endpoint(), &dir.join("join"), &flags));
    wait_for_tick(&id, 50, Duration::from_secs(30));
    relay.break_link();
    LinkBroken {
        out,
        id,
        run,
        joined,
        relay,
    }
}

/// The link between the join and the run is lost (the relay between them is killed) and
/// comes back on the same port: the join stops its controller but stays, joins again, and
/// the group resumes under a new epoch, counted as a restart and a lost link; every robot is
/// done, the join exits 0 at the end, nothing is left.
#[test]
fn a_lost_link_that_comes_back_resumes_the_group_under_a_new_epoch() {
    let LinkBroken {
        out,
        id,
        run,
        joined,
        relay,
    } = link_broken("remote-link-lost", &[]);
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
    let LinkBroken {
        out,
        id,
        run,
        joined,
        ..
    } = link_broken("remote-give-up", &["--give-up", "3"]);
    let joined = wait_with_watchdog(joined, LIMIT);
    let (join_out, join_err) = (text(&joined.stdout), text(&joined.stderr));
    assert_eq!(code(joined.status), 1, "join:\n{join_out}\n{join_err}");
    assert!(
        join_err.contains("did not come back within 3 s (--give-up)"),
        "{join_err}"
    );
    assert_nothing_left(&join_domain(&join_out));
    // The run saw the group's link go (its group down for good); then it is stopped.
    let events = out.join("events.jsonl");
    wait_until(
        Duration::from_secs(30),
        "the run sees away's link go",
        || {
            std::fs::read_to_string(&events).is_ok_and(|e| {
                e.lines()
                    .any(|l| l.contains("\"controller-failed\"") && l.contains("\"away\""))
            })
        },
    );
    // SAFETY: kill takes plain integers; the pid is our own child's.
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    wait_with_watchdog(run, LIMIT);
    assert_nothing_left(&id);
    assert_secret_gone(&id);
}
