//! A controller that misbehaves on purpose, for the supervision tests. It is started by
//! `fleet run --controller-bin` with fleet-controller's arguments; `FLEET_FIXTURE` says how it
//! misbehaves, and for the epochs it does not misbehave in it becomes the real
//! fleet-controller (exec), so that a restarted or swapped-in controller is the real one.
//!
//! * `crash-after:K` — epoch 1 answers K ticks (commands zero), then aborts: proves the
//!   watchdog stops the robots and the manager restarts a controller that crashed.
//! * `hang-after:K` — epoch 1 answers K ticks, then stops answering but stays alive: proves a
//!   hung controller is detected through the sim's watchdog, killed and replaced.
//! * `exit-after:K` — epoch 1 answers K ticks, then exits with status 0 (a bug's clean exit):
//!   proves an exit the manager did not ask for is a failure like any other, and restarted.
//! * `fail-at-start[:K]` — epochs 1 to K (default 1) exit with an error before they connect (as
//!   when iceoryx2 refuses a node): proves a restart before the first tick takes over (the sim
//!   used to wait for the standby to answer a state it had not published yet), and that a
//!   restart that fails is restarted again within `max-restarts`.
//! * `crash-on-swap` — epoch 1 is the real controller; every later epoch exits with an error
//!   at once: proves a swap to a controller that fails to come up keeps the old one.
//! * `bad-commands` — epoch 1 sends NaN to robot 0, far beyond the limits to robot 1, zero to
//!   the rest: proves bad commands are never applied as given, and are counted.

use std::os::unix::process::CommandExt;
use std::process::Command;
use std::time::Duration;

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::node::create_node;
use fleet_protocol::scenario::{self, Overrides};
use fleet_protocol::services;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{CommandHeader, RobotCommand, SCHEMA_VERSION};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let epoch: u32 = arg(&args, "--epoch")
        .and_then(|e| e.parse().ok())
        .unwrap_or(1);
    let fixture = std::env::var("FLEET_FIXTURE").unwrap_or_default();
    let (mode, k) = fixture
        .split_once(':')
        .map_or((fixture.as_str(), 0), |(m, k)| (m, k.parse().unwrap_or(0)));
    let misbehaves = match mode {
        "crash-on-swap" => epoch > 1,
        "fail-at-start" => epoch as u64 <= k.max(1),
        _ => epoch == 1,
    };
    if !misbehaves {
        let real = std::env::current_exe()
            .unwrap()
            .with_file_name("fleet-controller");
        let err = Command::new(real).args(&args).exec();
        panic!("cannot exec fleet-controller: {err}");
    }
    if mode == "fail-at-start" {
        eprintln!("fixture-controller: failing at start on purpose");
        std::process::exit(1);
    }
    if mode == "crash-on-swap" {
        eprintln!("fixture-controller: failing on purpose (epoch {epoch})");
        std::process::exit(3);
    }
    let scenario_path = arg(&args, "--scenario").expect("--scenario");
    let overrides = Overrides {
        robots: arg(&args, "--robots").and_then(|n| n.parse().ok()),
        ..Default::default()
    };
    let s = scenario::load(scenario_path.as_ref(), &overrides).expect("scenario");
    let n = s.robots.len();
    let domain = arg(&args, "--domain").expect("--domain");
    let node = create_node(&domain, "fixture-controller").unwrap();
    let commands = services::command_service(&node).unwrap();
    let publisher = commands
        .publisher_builder()
        .initial_max_slice_len(n)
        .create()
        .unwrap();
    let state = services::state_service(&node).unwrap();
    let subscriber = state.subscriber_builder().create().unwrap();
    let listener = services::state_ready_event(&node)
        .unwrap()
        .listener_builder()
        .create()
        .unwrap();
    let notifier = services::commands_ready_event(&node)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let mut answered = 0u64;
    while shutdown::requested().is_none() {
        let _ = listener.timed_wait(|_| {}, Duration::from_millis(100));
        let mut newest = None;
        while let Ok(Some(sample)) = subscriber.receive() {
            newest = Some(sample);
        }
        let Some(sample) = newest else { continue };
        if k > 0 && answered >= k {
            match mode {
                "crash-after" => std::process::abort(),
                "exit-after" => return,
                "hang-after" => loop {
                    std::thread::sleep(Duration::from_secs(1));
                    if shutdown::requested().is_some() {
                        return;
                    }
                },
                _ => {}
            }
        }
        let tick = sample.user_header().tick;
        let loan = publisher.loan_slice_uninit(n).unwrap();
        let mut out = loan.write_from_fn(|i| match (mode, i) {
            ("bad-commands", 0) => RobotCommand::parking(f64::NAN, 0.0, false),
            ("bad-commands", 1) => RobotCommand::parking(5.0, 0.0, false),
            _ => RobotCommand::parking(0.0, 0.0, false),
        });
        *out.user_header_mut() = CommandHeader {
            schema_version: SCHEMA_VERSION,
            layout_fingerprint: fleet_protocol::wire::LAYOUT_FINGERPRINT,
            epoch,
            tick,
            robot_count: n as u32,
            _reserved: 0,
            sent_at_ns: monotonic_ns(),
        };
        out.send().unwrap();
        notifier.notify().unwrap();
        answered += 1;
    }
}
