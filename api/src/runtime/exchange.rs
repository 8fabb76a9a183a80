//! The state/command loop of a controller process: wait for a state sample (the whole
//! fleet's), step the controller on it where it lies in shared memory, answer with one loaned
//! command sample of one command per robot of its group; epochs (active while the state
//! header's `active_epochs[group]` is its own, standby, deactivated), the takeover of a live
//! swap, the end of the run.
//!
//! It blocks on the state-ready event (no spinning) with a short timeout, so that it also
//! notices a stop request or a sim that went away.

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{
    check_wire, CommandHeader, RobotCommand, StateHeader, STATE_FLAG_END_OF_RUN,
};
use tracing::{debug, info};

use super::handover::Handover;
use super::ports::{Ports, SimGone};
use super::takeover::{self, Now, HANDOVER_TIMEOUT};
use super::Stop;
use crate::args::Takeover;
use crate::{Controller, Setup, Tick};

/// How often a waiting controller looks up from its wait.
const WAKE_INTERVAL: Duration = Duration::from_millis(100);
/// How long a deactivated controller keeps its frozen state published, at most (longer than
/// a successor waits for it).
const LINGER_TIMEOUT: Duration = HANDOVER_TIMEOUT.saturating_add(Duration::from_millis(500));

pub fn run<C: Controller>(
    controller: &mut C,
    setup: &Setup,
    ports: &mut Ports,
    handover: &Handover,
    takeover: Takeover,
) -> Result<Stop> {
    let n = setup.fleet.robots.len();
    let groups = setup.fleet.groups.len();
    let (g, group_len) = (setup.group.index, setup.group.robots.len());
    let epoch = setup.epoch;
    let stop = RobotCommand::parking(0.0, 0.0, false);
    let mut was_active = false;
    let mut last_answered: Option<u64> = None;
    let mut last_stepped: Option<u64> = None;
    let mut waiting: Option<takeover::Waiting> = None;
    loop {
        if let Some(signal) = shutdown::requested() {
            return Ok(Stop::Signal(signal));
        }
        ports.wait(WAKE_INTERVAL)?;
        let sample = match ports.newest_state()? {
            Err(SimGone) => return Ok(Stop::SimGone),
            Ok(None) => continue,
            Ok(Some(sample)) => sample,
        };
        let taken_ns = monotonic_ns();
        let header = *sample.user_header();
        let states = sample.payload();
        check_state(&header, states.len(), n, groups)?;
        let active = header.active_epoch(g) == epoch;
        if was_active && !active {
            // Deactivated: hand over the state as of the last tick stepped, and go.
            handover.freeze(controller, epoch, last_stepped.unwrap_or(0))?;
            info!(epoch, to = header.active_epoch(g), "handed over");
            drop(sample);
            return linger(ports, handover, header.tick);
        }
        let tick = Tick {
            tick: header.tick,
            time: header.sim_time,
            fleet: &setup.fleet,
            states,
            group: &setup.group,
        };
        if active && !was_active && header.tick > 0 {
            // Taking over mid-run.
            waiting = takeover::begin(takeover, controller, &tick);
        }
        let now = if active {
            takeover::step(&mut waiting, controller, handover, &tick)?
        } else {
            Now::Drive
        };
        was_active |= active;
        if !active && last_answered.is_some_and(|t| header.tick <= t) {
            continue; // a standby answers each tick once, so that the sim sees it is ready
        }
        last_answered = Some(header.tick);
        ports.answer(
            stop,
            || command_header(epoch, header.tick, group_len, taken_ns),
            |commands| match (active, now) {
                (false, _) => {}
                (true, Now::Drive) => controller.step(&tick, commands),
                (true, Now::Hold) => takeover::hold(&tick, commands),
            },
        )?;
        if active && now == Now::Drive {
            last_stepped = Some(header.tick);
            handover.keep_connected();
        }
        debug!(tick = header.tick, active, "answered");
        if header.flags & STATE_FLAG_END_OF_RUN != 0 {
            return Ok(Stop::EndOfRun);
        }
    }
}

/// A state sample of this run: its schema and layout, `robots` in the sample and the header
/// as the description's `n`, and the description's `groups`.
fn check_state(header: &StateHeader, robots: usize, n: usize, groups: usize) -> Result<()> {
    check_wire(header.schema_version, header.layout_fingerprint)?;
    if header.robot_count as usize != n || robots != n {
        bail!("the sim publishes {robots} robots but its fleet description lists {n}");
    }
    if header.group_count as usize != groups {
        bail!(
            "the sim's state names {} controller groups but its fleet description {groups}",
            header.group_count
        );
    }
    Ok(())
}

/// After freezing: keeps the handover publisher, and so its sample, alive until the sim
/// publishes a tick later than `deactivated_at` (in lockstep the successor has answered, so
/// its takeover is over), ends the run, or is gone; or until [`LINGER_TIMEOUT`] (longer than
/// the successor's handover wait). In iceoryx2 a publisher's sent but unread samples go with
/// its data segment: a controller that exits at once after freezing can lose the handover.
/// The publisher keeps connecting to new subscribers meanwhile (a successor that came late).
fn linger(ports: &mut Ports, handover: &Handover, deactivated_at: u64) -> Result<Stop> {
    let deadline = Instant::now() + LINGER_TIMEOUT;
    while Instant::now() < deadline {
        if let Some(signal) = shutdown::requested() {
            return Ok(Stop::Signal(signal));
        }
        handover.keep_connected();
        ports.wait(WAKE_INTERVAL)?;
        match ports.newest_state()? {
            Err(SimGone) => break,
            Ok(None) => {}
            Ok(Some(sample)) => {
                let header = sample.user_header();
                if header.tick > deactivated_at || header.flags & STATE_FLAG_END_OF_RUN != 0 {
                    break;
                }
            }
        }
    }
    debug!(deactivated_at, "the handover publisher goes");
    Ok(Stop::Deactivated)
}

/// The header of the answer to `tick`, sent now, its state sample taken at `taken_ns`.
fn command_header(epoch: u32, tick: u64, robots: usize, taken_ns: u64) -> CommandHeader {
    let sent_ns = monotonic_ns();
    let mut h = CommandHeader::new(epoch, tick, robots as u32, sent_ns);
    h.compute_ns = compute_ns(taken_ns, sent_ns);
    h
}

/// The controller's own time on a tick, for the command header: from taking the state sample
/// to sending the answer (ns, saturating at `u32::MAX`).
fn compute_ns(taken_ns: u64, sent_ns: u64) -> u32 {
    u32::try_from(sent_ns.saturating_sub(taken_ns)).unwrap_or(u32::MAX)
}
