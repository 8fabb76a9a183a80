//! A controller that misbehaves on purpose, for the supervision tests: the built-in controller
//! behind a wrapper [`Controller`] that misbehaves at its K-th tick, run by the same runtime as
//! every controller (`fleet_controller::api::run`). It is started by `fleet run
//! --controller-bin` with the standard arguments; `FLEET_FIXTURE` says how it misbehaves, and
//! in the epochs it does not misbehave in it is the built-in controller, so that a restarted or
//! swapped-in controller is the real one.
//!
//! * `crash-after:K` — epoch 1 drives K ticks, then aborts: proves the watchdog stops the
//!   robots and the manager restarts a controller that crashed.
//! * `panic-after:K` — epoch 1 drives K ticks, then panics in `step` (its message on stderr,
//!   as a Python controller's traceback when `step` raises): proves the manager shows the
//!   last lines of its log, the simulated time it failed at, and fails the run when it cannot
//!   restart it.
//! * `panic-from:K` — every epoch panics in `step` at the first tick ≥ K it steps (a bug in
//!   the controller that its restarts meet again): proves a controller that fails for good,
//!   its restarts exhausted, fails the run.
//! * `hang-after:K` — epoch 1 drives K ticks, then stops answering but stays alive: proves a
//!   hung controller is detected through the sim's watchdog, killed and replaced.
//! * `exit-after:K` — epoch 1 drives K ticks, then exits with status 0 (a bug's clean exit):
//!   proves an exit the manager did not ask for is a failure like any other, and restarted.
//! * `fail-at-start[:K]` — epochs 1 to K (default 1) exit with an error before they answer a
//!   tick: proves a restart before the first tick takes over (the sim used to wait for the
//!   standby to answer a state it had not published yet), and that a restart that fails is
//!   restarted again within `max-restarts`.
//! * `crash-then-fail:K` — epoch 1 drives K ticks, then aborts; the run's first new epoch
//!   (G + 1 in a run of G groups: the restart, when nothing was swapped before) exits with an
//!   error before it answers a tick; later epochs are the real controller: proves a restart
//!   that fails before it takes over leaves its group detached (the others drive on) until
//!   the next restart.
//! * `crash-on-swap` — epoch 1 is the real controller; every later epoch exits with an error
//!   at once: proves a swap to a controller that fails to come up keeps the old one.
//! * `hang-in-freeze` — epoch 1 drives, and hangs for good when a swap deactivates it (in
//!   `freeze`, ignoring SIGTERM): proves the manager kills a retired controller that does not
//!   hand over and exit, that its successor misses no tick meanwhile, and that the swap's
//!   answer says the handover was lost.
//! * `broken-gain` — an epoch whose `controller.parking.k1` is 0.77 panics at its first step
//!   (a swap to settings the controller cannot run with): proves a swap's new controller
//!   that fails at once is rolled back, the group's restart running the settings it replaced.
//! * `bad-commands` — epoch 1 sends NaN to robot 0, far beyond the limits to robot 1, stops
//!   to the rest: proves bad commands are never applied as given, and are counted.
//!
//! It drives its controller group (`--group NAME` / `FLEET_GROUP`, as every controller):
//! "epoch 1" above is the group's first epoch (group g's is g + 1; `fail-at-start:K` fails
//! in it and in epochs 1 to K), and "robot 0, 1" the group's first two robots.
//! `FLEET_FIXTURE=MODE[:K]@GROUP` makes only the group named GROUP misbehave.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::bail;
use fleet_controller::api::{self, Controller, RobotCommand, StateFormat, Tick};
use fleet_controller::builtin::Builtin;
use fleet_protocol::shutdown;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Misbehaviour {
    None,
    CrashAfter(u64),
    PanicAfter(u64),
    PanicFrom(u64),
    HangAfter(u64),
    HangInFreeze,
    ExitAfter(u64),
    BadCommands,
}

struct Fixture {
    builtin: Builtin,
    misbehaviour: Misbehaviour,
    stepped: u64,
}

impl Controller for Fixture {
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]) {
        match self.misbehaviour {
            Misbehaviour::CrashAfter(k) if self.stepped >= k => std::process::abort(),
            Misbehaviour::PanicAfter(k) if self.stepped >= k => {
                panic!(
                    "step failed on purpose at tick {} (t = {:.2} s)",
                    tick.tick, tick.time
                )
            }
            Misbehaviour::PanicFrom(k) if tick.tick >= k => {
                panic!(
                    "step failed on purpose at tick {} (t = {:.2} s)",
                    tick.tick, tick.time
                )
            }
            Misbehaviour::ExitAfter(k) if self.stepped >= k => std::process::exit(0),
            Misbehaviour::HangAfter(k) if self.stepped >= k => {
                while shutdown::requested().is_none() {
                    std::thread::sleep(Duration::from_secs(1));
                }
            }
            Misbehaviour::BadCommands => {
                // The group's first two robots; the rest keep the stop they were preset to.
                if let Some(c) = commands.get_mut(0) {
                    *c = RobotCommand::parking(f64::NAN, 0.0, false);
                }
                if let Some(c) = commands.get_mut(1) {
                    *c = RobotCommand::parking(5.0, 0.0, false);
                }
            }
            _ => self.builtin.step(tick, commands),
        }
        self.stepped += 1;
    }

    fn state_format(&self) -> Option<StateFormat> {
        self.builtin.state_format()
    }

    fn freeze(&self) -> Vec<u8> {
        if self.misbehaviour == Misbehaviour::HangInFreeze && self.stepped > 0 {
            // Deactivated by a swap (the freeze at start, for the handover's size, passes).
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
        self.builtin.freeze()
    }

    fn thaw(&mut self, bytes: &[u8]) -> bool {
        self.builtin.thaw(bytes)
    }

    fn rebuild(&mut self, tick: &Tick) {
        self.builtin.rebuild(tick)
    }
}

fn main() -> ExitCode {
    let fixture = std::env::var("FLEET_FIXTURE").unwrap_or_default();
    // `MODE[:K][@GROUP]`: only the group named GROUP misbehaves (the others are the built-in
    // controller); without @GROUP every group does.
    let (fixture, only_group) = fixture
        .split_once('@')
        .map_or((fixture.as_str(), None), |(f, g)| (f, Some(g.to_owned())));
    let (mode, k) = fixture
        .split_once(':')
        .map_or((fixture, 0), |(m, k)| (m, k.parse().unwrap_or(0)));
    api::run("fixture-controller", |setup| {
        let epoch = setup.epoch;
        // The group's first epoch: group g's is g + 1.
        let first = setup.group.index as u32 + 1;
        let mode = match &only_group {
            Some(name) if *name != setup.group.name => "",
            _ => mode,
        };
        let misbehaviour = match mode {
            "fail-at-start" if epoch == first || u64::from(epoch) <= k.max(1) => {
                bail!("failing at start on purpose")
            }
            "crash-on-swap" if epoch > first => bail!("failing on purpose (epoch {epoch})"),
            "crash-then-fail" if epoch == setup.fleet.groups.len() as u32 + 1 => {
                bail!("failing at start on purpose (the restart, epoch {epoch})")
            }
            "panic-from" => Misbehaviour::PanicFrom(k),
            "broken-gain" if setup.fleet.parking.k1 == 0.77 => Misbehaviour::PanicAfter(0),
            _ if epoch > first => Misbehaviour::None,
            "crash-after" | "crash-then-fail" => Misbehaviour::CrashAfter(k),
            "panic-after" => Misbehaviour::PanicAfter(k),
            "hang-after" => Misbehaviour::HangAfter(k),
            "hang-in-freeze" => Misbehaviour::HangInFreeze,
            "exit-after" => Misbehaviour::ExitAfter(k),
            "bad-commands" => Misbehaviour::BadCommands,
            _ => Misbehaviour::None,
        };
        Ok(Fixture {
            builtin: Builtin::make(setup)?,
            misbehaviour,
            stepped: 0,
        })
    })
}
