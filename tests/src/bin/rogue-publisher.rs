//! A rogue publisher on a run's command service, for the bad-command tests: it floods the
//! service with samples under a foreign epoch, samples claiming the active epoch, and samples
//! with the wrong robot count — as fast as it can, until stopped. Proves that the sim refuses
//! them (by epoch, by publisher, by count, counting each), that a flood cannot stall it, and
//! that the run is unchanged by it.
//!
//! Usage: rogue-publisher DOMAIN ROBOTS

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{CommandHeader, RobotCommand, SCHEMA_VERSION};

fn main() {
    shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (domain, robots): (&str, usize) = (&args[0], args[1].parse().unwrap());
    let node = create_node(domain, "rogue-publisher").unwrap();
    let service = services::command_service(&node).unwrap();
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(robots + 1)
        .create()
        .unwrap();
    let notifier = services::commands_ready_event(&node)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let mut i = 0u64;
    while shutdown::requested().is_none() {
        // Cycle: a foreign epoch; the active epoch (an impostor: another publisher owns it); a
        // wrong robot count.
        let (epoch, tick, count) = match i % 3 {
            0 => (99, u64::MAX / 2, robots),
            1 => (1, 0, robots),
            _ => (1, u64::MAX / 2, robots + 1),
        };
        let loan = publisher.loan_slice_uninit(count).unwrap();
        let mut out = loan.write_from_fn(|_| RobotCommand::parking(0.5, 1.0, true));
        *out.user_header_mut() = CommandHeader {
            schema_version: SCHEMA_VERSION,
            layout_fingerprint: fleet_protocol::wire::LAYOUT_FINGERPRINT,
            epoch,
            tick,
            robot_count: count as u32,
            _reserved: 0,
            sent_at_ns: monotonic_ns(),
        };
        let _ = out.send();
        let _ = notifier.notify();
        i += 1;
        if i.is_multiple_of(64) {
            std::thread::yield_now();
        }
    }
}
