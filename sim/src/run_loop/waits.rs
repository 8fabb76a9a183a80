//! The sim's waits: for a controller to connect, for an answer (lockstep), for a standby to
//! be ready. Each blocks on the commands-ready event in steps of at most [`MAX_WAIT`], keeps
//! the heartbeat saying what it waits for, and ends early on a stop request.

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use fleet_protocol::shutdown;
use fleet_protocol::wire::{Refusal, WaitReason};
use tracing::warn;

use super::parts::{note_refusal, Run};
use crate::exchange::SimPorts;
use crate::heartbeat::Heartbeat;
use crate::intake::{Due, PendingSwap};
use crate::timings::Stamps;

/// Longest single wait, so that a stop request is seen promptly.
pub const MAX_WAIT: Duration = Duration::from_millis(50);

/// Calls `ready` until it says yes, blocking on the commands-ready event in between, until
/// `deadline` or a stop request; the heartbeat says meanwhile that the sim waits at `tick`
/// for `reason`, and names the newest refusal (a controller refused as it comes up is told
/// apart from one that is slow). Returns whether `ready` said yes.
fn until(
    run: &mut Run<'_>,
    deadline: Instant,
    (tick, reason): (u64, WaitReason),
    mut ready: impl FnMut(&mut Run<'_>) -> Result<bool>,
) -> Result<bool> {
    loop {
        if ready(run)? {
            return Ok(true);
        }
        note_refusal(&mut run.beat.status, &run.intake);
        let now = Instant::now();
        if now >= deadline || shutdown::requested().is_some() {
            return Ok(false);
        }
        run.beat.keep_alive(&run.ports, tick, reason)?;
        run.ports
            .wait_for_commands((deadline - now).min(MAX_WAIT))?;
    }
}

/// Lockstep: waits for the answer to state `answer` (published at `stamps.published_ns`),
/// up to the startup timeout at tick 0 and `lockstep-timeout` after; without it every robot
/// stops (the watchdog) and the run goes on, except at tick 0, where it is an error. A
/// restarted controller can take over meanwhile (its answer to `answer` switches to it).
pub fn for_answer(run: &mut Run<'_>, answer: u64, stamps: Stamps) -> Result<()> {
    let first = run.tick == 0;
    let timeout = if first {
        run.cfg.startup_timeout
    } else {
        Duration::from_secs_f64(run.s.timing.lockstep_timeout)
    };
    let reason = if first {
        WaitReason::FirstCommands
    } else {
        WaitReason::Commands
    };
    let epoch_before = run.intake.active_epoch;
    let due = Due {
        oldest: answer,
        takeover_at: Some(answer),
    };
    let deadline = Instant::now() + timeout;
    // The heartbeat names the tick awaited: `answer`, one behind `run.tick` when pipelined.
    let got = until(run, deadline, (answer, reason), |run| {
        // A restarted controller can take over while the sim waits for a dead one.
        run.take_control()?;
        run.take_commands(due, stamps)?;
        Ok(run.intake.last_tick == Some(answer))
    })?;
    if !got && shutdown::requested().is_none() {
        if first {
            let (epoch, why) = run.intake.refused;
            if why != Refusal::None && epoch == run.intake.active_epoch {
                bail!(
                    "the controller of epoch {epoch} was refused: {}",
                    why.as_str()
                );
            }
            bail!(
                "the controller connected but did not answer the first state within {:?}",
                run.cfg.startup_timeout
            );
        }
        warn!(
            tick = run.tick,
            answer, "no commands within lockstep-timeout: stopping every robot"
        );
        run.stop_all();
    }
    if run.intake.active_epoch != epoch_before {
        // Switched mid-wait: said before the next state retires the old controller.
        run.report_full(WaitReason::Nothing)?;
    }
    Ok(())
}

/// Lockstep: waits until the standby of `swap` has published (it answers every state it
/// sees). Returns whether it did within the startup timeout.
pub fn for_standby(run: &mut Run<'_>, swap: PendingSwap) -> Result<bool> {
    let tick = run.intake.last_tick.unwrap_or(0);
    let due = Due {
        oldest: tick + 1,
        takeover_at: None,
    };
    let stamps = Stamps {
        published_ns: run.published_ns,
        waiting_since_ns: None,
    };
    let deadline = Instant::now() + run.cfg.startup_timeout;
    until(run, deadline, (tick + 1, WaitReason::Standby), |run| {
        run.take_commands(due, stamps)?;
        Ok(run.intake.newest_epoch_seen >= swap.epoch)
    })
}

/// Before tick 0: waits until a controller is subscribed and publishing, so that no tick is
/// lost at start-up.
pub fn for_controller(ports: &SimPorts, beat: &mut Heartbeat, timeout: Duration) -> Result<()> {
    let deadline = Instant::now() + timeout;
    beat.waiting(ports, 0, WaitReason::ControllerConnect)?;
    while !ports.controller_connected() {
        ports.serve_description();
        beat.keep_alive(ports, 0, WaitReason::ControllerConnect)?;
        if shutdown::requested().is_some() {
            return Ok(()); // the loop's first tick ends the run as interrupted
        }
        if Instant::now() >= deadline {
            bail!("no controller connected within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}
