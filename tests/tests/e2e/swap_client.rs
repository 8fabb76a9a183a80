//! `fleet swap` as a client of a live run: more of them at once than the run's client slots
//! each get an answer or a clear "busy" and leak no slot; one waiting for its answer ends at
//! once on Ctrl-C (130, "interrupted") or when the run dies under it; the answer of a swap
//! cut short by the run's end names the epoch really in charge.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(90);

fn swap_cmd(run: &str, args: &[&str]) -> Command {
    let mut cmd = Command::new(bin("fleet"));
    cmd.arg("swap")
        .arg(run)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    cmd
}

fn all(out: &Output) -> String {
    format!("{}{}", text(&out.stdout), text(&out.stderr))
}

/// A `fleet swap` to a program that never comes up (a `sleep` that ignores the standard
/// arguments), started in the background and waiting once the manager has taken its request:
/// it waits for the run's startup timeout.
#[allow(clippy::zombie_processes)] // the caller waits for the child it gets back
fn pending_swap(run: &str, out: &Path) -> Child {
    let child = swap_cmd(run, &["--controller", "sh -c 'exec sleep 600'"])
        .spawn()
        .unwrap();
    wait_until(LIMIT, "the manager to take the swap request", || {
        std::fs::read_to_string(out.join("events.jsonl"))
            .is_ok_and(|e| e.contains("\"swap-requested\""))
    });
    child
}

fn signal(child: &Child, signal: i32) {
    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(child.id() as i32, signal) };
}

#[test]
fn more_concurrent_swaps_than_client_slots_each_get_an_answer_or_a_clear_busy_and_leak_no_slot() {
    let dir = scratch("swap-slots");
    let out = dir.join("run");
    let (run, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    // Twice the client slots (4), all at once.
    let swaps: Vec<Child> = (0..8)
        .map(|_| {
            swap_cmd(&domain, &["--set", "controller.parking.k1=0.8"])
                .spawn()
                .unwrap()
        })
        .collect();
    let outs: Vec<Output> = swaps
        .into_iter()
        .map(|s| wait_with_watchdog(s, LIMIT))
        .collect();
    let mut in_charge = 0;
    for out in &outs {
        let said = all(out);
        assert!(!said.contains("Exceeds"), "a raw iceoryx2 error:\n{said}");
        match code(out.status) {
            0 => {
                assert!(said.contains("is in charge"), "{said}");
                in_charge += 1;
            }
            1 => assert!(
                said.contains("busy") || said.contains("try again"),
                "a failed swap says why, and that it may be tried again:\n{said}"
            ),
            other => panic!("exit {other}:\n{said}"),
        }
    }
    assert!(in_charge >= 1, "at least one swap went through");
    // No slot was leaked: one more swap gets in and goes through.
    let again = wait_with_watchdog(
        swap_cmd(&domain, &["--set", "controller.parking.k1=0.7"])
            .spawn()
            .unwrap(),
        LIMIT,
    );
    assert_eq!(code(again.status), 0, "{}", all(&again));
    signal(&run, libc::SIGTERM);
    let run = wait_with_watchdog(run, LIMIT);
    assert_eq!(code(run.status), 143, "{}", text(&run.stderr));
    assert_nothing_left(&domain);
}

#[test]
fn ctrl_c_on_a_waiting_fleet_swap_exits_130_saying_interrupted() {
    let dir = scratch("swap-ctrl-c");
    let out = dir.join("run");
    let (run, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    let waiting = pending_swap(&domain, &out);
    signal(&waiting, libc::SIGINT);
    let waiting = wait_with_watchdog(waiting, LIMIT);
    let said = all(&waiting);
    assert_eq!(code(waiting.status), 130, "{said}");
    assert!(said.contains("interrupted"), "{said}");
    assert!(!said.contains("no answer"), "{said}");
    signal(&run, libc::SIGTERM);
    let run = wait_with_watchdog(run, LIMIT);
    assert_eq!(code(run.status), 143, "{}", text(&run.stderr));
    assert_nothing_left(&domain);
}

#[test]
fn a_run_stopped_during_a_pending_swap_names_the_epoch_in_charge() {
    let dir = scratch("swap-run-ends");
    let out = dir.join("run");
    let (run, domain) = start_run(&config("tests/long-realtime.toml"), &out, &[]);
    let waiting = pending_swap(&domain, &out);
    signal(&run, libc::SIGINT);
    let waiting = wait_with_watchdog(waiting, LIMIT);
    let said = all(&waiting);
    assert_eq!(code(waiting.status), 1, "{said}");
    assert!(
        said.contains("epoch 1 stays in charge") && said.contains("the run ended before the swap"),
        "{said}"
    );
    let run = wait_with_watchdog(run, LIMIT);
    assert_eq!(code(run.status), 130, "{}", text(&run.stderr));
    assert_nothing_left(&domain);
}

#[test]
fn a_run_killed_while_a_swap_waits_ends_the_wait_saying_so() {
    let dir = scratch("swap-run-dies");
    let out = dir.join("run");
    // The swap would wait 60 s + 30 s for an answer: the watchdog below is shorter.
    let (run, domain) = start_run(
        &config("tests/long-realtime.toml"),
        &out,
        &["--startup-timeout", "60"],
    );
    let waiting = pending_swap(&domain, &out);
    signal(&run, libc::SIGKILL);
    let waiting = wait_with_watchdog(waiting, Duration::from_secs(45));
    let said = all(&waiting);
    assert_eq!(code(waiting.status), 1, "{said}");
    assert!(
        said.contains("is gone") && said.contains(&format!("pid {}", run.id())),
        "{said}"
    );
    let _ = wait_with_watchdog(run, LIMIT);
    // The killed run's children die with it; `fleet clean` removes what they left.
    wait_until(LIMIT, "the killed run's children to end", || {
        processes_of(&domain).is_empty()
    });
    // Its record, or by name (a `fleet run` elsewhere on the host may have reaped the record
    // first: each reaps the dead runs of the registry it shares).
    for args in [vec!["clean"], vec!["clean", "--domain", domain.as_str()]] {
        let mut clean = fleet();
        clean.args(&args);
        let cleaned = run_with_watchdog(clean, LIMIT);
        assert_eq!(code(cleaned.status), 0, "{args:?}: {}", all(&cleaned));
    }
    assert_nothing_left(&domain);
}
