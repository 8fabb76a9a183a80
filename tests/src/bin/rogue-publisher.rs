//! A rogue publisher on a run's command service, for the bad-command tests. As fast as it
//! can, until stopped, it publishes, by MODE:
//!
//! * `flood` (the default) — samples under a foreign epoch answering a tick never published,
//!   samples claiming the active epoch 1 (an impostor: another publisher owns it), and samples
//!   of another foreign epoch with the wrong robot count. Proves that the sim refuses them (by
//!   tick, by publisher, by count, counting each), that a flood cannot stall it, and that the
//!   run is unchanged by it.
//! * `wrong-layout:E` — samples of epoch E, the right schema version but another layout
//!   fingerprint (a program built against other wire layouts of the same size).
//! * `wrong-schema:E` — samples of epoch E of another wire schema version.
//! * `wrong-count:E` — samples of epoch E with one command more than the fleet has robots.
//! * `future-tick:E` — well-formed samples of epoch E answering a tick the sim has not
//!   published.
//! * `stale-tick:E` — epoch E's controller (the one in charge, its first publisher): it
//!   answers each state it sees, the first 10 with their own tick, then with a tick 5 behind
//!   (one it answered already) while that newer state is out.
//!
//! These prove that the sim reports the refusal by epoch and reason on its status; they
//! subscribe to the state as a controller does, so that a sim waiting at start for a
//! controller takes the rogue for one.
//!
//! It prints `publishing` once its first samples of every kind are out.
//!
//! It publishes on the command service of the group `--group NAME` (else `FLEET_GROUP`, else
//! the one group of a run without `[[controllers]]`), ROBOTS being that group's size, in a
//! run of `--groups G` groups (default 1).
//!
//! Usage: rogue-publisher DOMAIN ROBOTS [MODE] [--group NAME] [--groups G]

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{CommandHeader, RobotCommand, SCHEMA_VERSION};

fn main() {
    shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let group = take_option(&mut args, "--group")
        .or_else(|| std::env::var("FLEET_GROUP").ok().filter(|g| !g.is_empty()))
        .unwrap_or_else(|| fleet_protocol::scenario::DEFAULT_GROUP.to_owned());
    let groups: usize = take_option(&mut args, "--groups").map_or(1, |g| g.parse().unwrap());
    let (domain, robots): (&str, usize) = (&args[0], args[1].parse().unwrap());
    let mode = args.get(2).map_or("flood", String::as_str);
    let (mode, rogue_epoch) = mode
        .split_once(':')
        .map_or((mode, 0), |(m, e)| (m, e.parse().expect("MODE:EPOCH")));
    assert!(
        matches!(
            mode,
            "flood"
                | "wrong-layout"
                | "wrong-schema"
                | "wrong-count"
                | "future-tick"
                | "stale-tick"
        ),
        "unknown mode {mode}"
    );
    let node = create_node(domain, "rogue-publisher").unwrap();
    let service = services::command_service(&node, &group).unwrap();
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(robots + 1)
        .create()
        .unwrap();
    let notifier = services::commands_ready_event(&node, groups)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    // In the refusal modes it subscribes to the state too, as a controller does, so that a
    // sim waiting for a controller sees one connected and refuses its answers.
    let state = (mode != "flood").then(|| {
        services::state_service(&node, groups)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap()
    });
    if mode == "stale-tick" {
        let state = state.expect("subscribed");
        return answer_stale(&state, &publisher, &notifier, rogue_epoch, robots);
    }
    let mut i = 0u64;
    while shutdown::requested().is_none() {
        // Flood, cycling: a foreign epoch at a future tick; the active epoch (an impostor:
        // another publisher owns it); another foreign epoch with a wrong robot count.
        let (epoch, tick, count) = match (mode, i % 3) {
            ("wrong-layout" | "wrong-schema", _) => (rogue_epoch, 0, robots),
            ("wrong-count", _) => (rogue_epoch, 0, robots + 1),
            ("future-tick", _) => (rogue_epoch, u64::MAX / 2, robots),
            (_, 0) => (99, u64::MAX / 2, robots),
            (_, 1) => (1, 0, robots),
            _ => (98, 0, robots + 1),
        };
        let layout_fingerprint = if mode == "wrong-layout" {
            !fleet_protocol::wire::LAYOUT_FINGERPRINT
        } else {
            fleet_protocol::wire::LAYOUT_FINGERPRINT
        };
        let loan = publisher.loan_slice_uninit(count).unwrap();
        let mut out = loan.write_from_fn(|_| RobotCommand::parking(0.5, 1.0, true));
        *out.user_header_mut() = CommandHeader {
            schema_version: if mode == "wrong-schema" {
                SCHEMA_VERSION + 1
            } else {
                SCHEMA_VERSION
            },
            layout_fingerprint,
            epoch,
            tick,
            robot_count: count as u32,
            compute_ns: 0,
            sent_at_ns: monotonic_ns(),
        };
        let _ = out.send();
        let _ = notifier.notify();
        i += 1;
        if i == 3 {
            // Every kind of sample is out: say so, for a test that waits for it.
            use std::io::Write as _;
            let mut stdout = std::io::stdout();
            let _ = writeln!(stdout, "publishing");
            let _ = stdout.flush();
        }
        if mode != "flood" {
            std::thread::sleep(std::time::Duration::from_millis(5));
        } else if i.is_multiple_of(64) {
            std::thread::yield_now();
        }
    }
}

type StateSubscriber = iceoryx2::port::subscriber::Subscriber<
    services::Ipc,
    [fleet_protocol::wire::RobotState],
    fleet_protocol::wire::StateHeader,
>;
type CommandPublisher =
    iceoryx2::port::publisher::Publisher<services::Ipc, [RobotCommand], CommandHeader>;

/// `stale-tick`: answers each new state of the sim as epoch `epoch`, the first 10 with their
/// own tick, then with a tick 5 behind, until stopped.
fn answer_stale(
    state: &StateSubscriber,
    publisher: &CommandPublisher,
    notifier: &iceoryx2::port::notifier::Notifier<services::Ipc>,
    epoch: u32,
    robots: usize,
) {
    let mut answered = 0u64;
    let mut last: Option<u64> = None;
    while shutdown::requested().is_none() {
        let mut newest = None;
        while let Ok(Some(sample)) = state.receive() {
            newest = Some(sample.user_header().tick);
        }
        let Some(tick) = newest.filter(|t| last.is_none_or(|l| *t > l)) else {
            std::thread::sleep(std::time::Duration::from_millis(1));
            continue;
        };
        last = Some(tick);
        let answer = if answered < 10 {
            tick
        } else {
            tick.saturating_sub(5)
        };
        answered += 1;
        let loan = publisher.loan_slice_uninit(robots).unwrap();
        let mut out = loan.write_from_fn(|_| RobotCommand::parking(0.0, 0.0, false));
        *out.user_header_mut() = CommandHeader {
            schema_version: SCHEMA_VERSION,
            layout_fingerprint: fleet_protocol::wire::LAYOUT_FINGERPRINT,
            epoch,
            tick: answer,
            robot_count: robots as u32,
            compute_ns: 0,
            sent_at_ns: monotonic_ns(),
        };
        let _ = out.send();
        let _ = notifier.notify();
    }
}

/// Removes `name VALUE` from `args`, returning VALUE.
fn take_option(args: &mut Vec<String>, name: &str) -> Option<String> {
    let at = args.iter().position(|a| a == name)?;
    let value = args.get(at + 1).cloned().expect("an option's value");
    args.drain(at..at + 2);
    Some(value)
}
