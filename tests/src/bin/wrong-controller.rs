//! A controller program that speaks the wire wrongly, for the launch tests: started by the
//! manager like any controller (`fleet run --controller "wrong-controller MODE"`, the
//! standard arguments appended, its domain, epoch and scenario taken from `FLEET_DOMAIN`,
//! `FLEET_EPOCH` and `FLEET_SCENARIO`, its group from `--group` or `FLEET_GROUP`), it
//! subscribes to the state and publishes commands on its group's service as a controller
//! does, so the sim takes it for one, and publishes by MODE, until stopped:
//!
//! * `wrong-layout` — samples of its epoch with the right schema but another layout
//!   fingerprint (a program built against other wire layouts of the same size);
//! * `future-tick` — well-formed samples of its epoch answering a tick never published;
//! * `wrong-types` — opens the state service with another payload type (`[u64]`, a program
//!   whose wire types are not ours at all): iceoryx2 refuses it, and it exits 1 saying why.
//!
//! Proves that the manager names the sim's refusal at once (the run's start, a swap) instead
//! of waiting for the startup timeout, and leaves nothing behind.
//!
//! Usage: wrong-controller MODE [standard arguments: only --group is read]

use std::process::ExitCode;
use std::time::Duration;

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::scenario::{self, Overrides};
use fleet_protocol::services;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{CommandHeader, RobotCommand, LAYOUT_FINGERPRINT, SCHEMA_VERSION};

fn main() -> ExitCode {
    shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    let mode = std::env::args().nth(1).unwrap_or_default();
    if !matches!(
        mode.as_str(),
        "wrong-layout" | "future-tick" | "wrong-types"
    ) {
        eprintln!(
            "wrong-controller: MODE must be wrong-layout, future-tick or wrong-types, not {mode:?}"
        );
        return ExitCode::from(2);
    }
    let (Ok(domain), Some(epoch)) = (
        std::env::var("FLEET_DOMAIN"),
        std::env::var("FLEET_EPOCH")
            .ok()
            .and_then(|e| e.parse::<u32>().ok()),
    ) else {
        eprintln!("wrong-controller: FLEET_DOMAIN and FLEET_EPOCH must be set");
        return ExitCode::from(2);
    };
    // Its group's size and the run's groups, from the frozen scenario it is given (as a
    // controller sizes its ports before the sim publishes anything).
    let scenario = std::env::var_os("FLEET_SCENARIO").map(std::path::PathBuf::from);
    let (group, groups, robots) = match scenario.map(|p| scenario::load(&p, &Overrides::default()))
    {
        Some(Ok(s)) => {
            let g = match group_arg() {
                None if s.groups.len() == 1 => 0,
                None => {
                    eprintln!("wrong-controller: --group or FLEET_GROUP must name the group");
                    return ExitCode::from(2);
                }
                Some(name) => match s.group_index(&name) {
                    Some(g) => g,
                    None => {
                        eprintln!("wrong-controller: no controller group {name:?}");
                        return ExitCode::from(2);
                    }
                },
            };
            (
                s.groups[g].name.clone(),
                s.groups.len(),
                s.groups[g].robots.len(),
            )
        }
        Some(Err(e)) => {
            eprintln!("wrong-controller: {e}");
            return ExitCode::from(2);
        }
        None => {
            eprintln!("wrong-controller: FLEET_SCENARIO must be set");
            return ExitCode::from(2);
        }
    };
    let node = create_node(&domain, &format!("wrong-controller-e{epoch}")).unwrap();
    if mode == "wrong-types" {
        use iceoryx2::prelude::ServiceName;
        let name = ServiceName::new(services::STATE_SERVICE).unwrap();
        let open = || {
            node.service_builder(&name)
                .publish_subscribe::<[u64]>()
                .user_header::<fleet_protocol::wire::StateHeader>()
                .open()
        };
        // The sim may not have created the service yet: wait for it, as a controller does.
        let mut opened = open();
        for _ in 0..500 {
            match &opened {
                Err(e) if format!("{e:?}").contains("DoesNotExist") => {
                    std::thread::sleep(Duration::from_millis(20));
                    opened = open();
                }
                _ => break,
            }
        }
        return match opened {
            Err(e) => {
                eprintln!(
                    "wrong-controller: cannot open {}: {e:?}",
                    services::STATE_SERVICE
                );
                ExitCode::from(1)
            }
            Ok(_) => {
                eprintln!("wrong-controller: iceoryx2 opened the state with other types");
                ExitCode::from(3)
            }
        };
    }
    let state = services::state_service(&node, groups)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let commands = services::command_service(&node, &group)
        .unwrap()
        .publisher_builder()
        .initial_max_slice_len(robots)
        .create()
        .unwrap();
    let ready = services::commands_ready_event(&node, groups)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    eprintln!(
        "wrong-controller: epoch {epoch}, group {group} of {robots} robots, publishing {mode} \
         samples"
    );
    while shutdown::requested().is_none() {
        let (layout_fingerprint, tick) = match mode.as_str() {
            "wrong-layout" => (!LAYOUT_FINGERPRINT, 0),
            _ => (LAYOUT_FINGERPRINT, u64::MAX / 2),
        };
        let loan = commands.loan_slice_uninit(robots).unwrap();
        let mut out = loan.write_from_fn(|_| RobotCommand::parking(0.0, 0.0, false));
        *out.user_header_mut() = CommandHeader {
            schema_version: SCHEMA_VERSION,
            layout_fingerprint,
            epoch,
            tick,
            robot_count: robots as u32,
            compute_ns: 0,
            sent_at_ns: monotonic_ns(),
        };
        let _ = out.send();
        let _ = ready.notify();
        std::thread::sleep(Duration::from_millis(5));
    }
    // Ports before the node: nothing stays in /dev/shm.
    drop((ready, commands, state));
    drop(node);
    ExitCode::from(143)
}

/// `--group NAME` among the standard arguments, else `FLEET_GROUP`.
fn group_arg() -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == "--group")
        .and_then(|i| args.get(i + 1).cloned())
        .or_else(|| {
            args.iter()
                .find_map(|a| a.strip_prefix("--group=").map(str::to_owned))
        })
        .or_else(|| std::env::var("FLEET_GROUP").ok().filter(|g| !g.is_empty()))
}
