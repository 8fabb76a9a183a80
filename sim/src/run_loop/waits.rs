//! The sim's waits: for every group's controller to connect, for every attached group's
//! answer (lockstep), for a group's standby to be ready. Each blocks on the commands-ready event in steps of at most [`MAX_WAIT`], keeps
//! the heartbeat saying what it waits for, and ends early on a stop request.

use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use fleet_protocol::group_set::GroupSet;
use fleet_protocol::shutdown;
use fleet_protocol::wire::{Refusal, WaitReason};
use tracing::warn;

use super::parts::{note_refusal, Run};
use crate::exchange::SimPorts;
use crate::heartbeat::Heartbeat;
use crate::intake::{Due, Intake, PendingSwap};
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

/// Lockstep: waits for every attached group's answer to state `answer` (published at
/// `stamps.published_ns`; with every group detached, for all: [`Intake::awaited`]), up to the startup timeout at tick 0 and `lockstep-timeout` after;
/// the robots of a group still without it then stop (the watchdog) and the run goes on,
/// except at tick 0, where it is an error naming the group. A restarted controller can take
/// over meanwhile (its answer to `answer` switches its group to it).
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
    let epochs_before = run.intake.active_epochs();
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
        let missing = run.intake.awaited(answer);
        run.beat.status.waiting_groups = missing.to_wire();
        Ok(missing.is_empty())
    })?;
    run.beat.status.waiting_groups = 0;
    if !got && shutdown::requested().is_none() {
        let missing = run.intake.awaited(answer);
        if first {
            return Err(first_answer_missing(run, missing));
        }
        if run.s.groups.len() == 1 {
            warn!(
                tick = run.tick,
                answer, "no commands within lockstep-timeout: stopping every robot"
            );
        } else {
            warn!(
                tick = run.tick,
                answer,
                "no commands within lockstep-timeout from group {}: stopping its robots",
                run.intake.describe(missing)
            );
        }
        run.stop_groups(missing);
    }
    if run.intake.active_epochs() != epochs_before {
        // Switched mid-wait: said before the next state retires the old controller.
        run.report_full(WaitReason::Nothing)?;
    }
    Ok(())
}

/// Tick 0 failed: a controller never answered (or was refused at) the first state. The run
/// ends there with its summary (`ended_by: "no-controller"`), and the sim fails with this.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NoFirstAnswer(pub String);

/// Why tick 0 failed: a group in `missing` (the first, or the one whose epoch was refused)
/// never answered the first state.
fn first_answer_missing(run: &Run<'_>, missing: GroupSet) -> anyhow::Error {
    NoFirstAnswer(first_answer_missing_why(run, missing).to_string()).into()
}

fn first_answer_missing_why(run: &Run<'_>, missing: GroupSet) -> anyhow::Error {
    let gates = &run.intake.groups;
    let (epoch, why) = run.intake.refused;
    let in_missing = |g: usize| missing.contains(g);
    let refused = (why != Refusal::None)
        .then(|| (0..gates.len()).find(|&g| in_missing(g) && gates[g].active_epoch == epoch))
        .flatten();
    let g = refused
        .or_else(|| (0..gates.len()).find(|&g| in_missing(g)))
        .unwrap_or(0);
    let whose = if gates.len() == 1 {
        format!("the controller of epoch {}", gates[g].active_epoch)
    } else {
        format!(
            "the controller of group `{}` (epoch {})",
            gates[g].name, gates[g].active_epoch
        )
    };
    if refused.is_some() {
        return anyhow!("{whose} was refused: {}", why.as_str());
    }
    if gates.len() == 1 {
        // As it always said: a lone controller is not named.
        return anyhow!(
            "the controller connected but did not answer the first state within {:?}",
            run.cfg.startup_timeout
        );
    }
    anyhow!(
        "{whose} connected but did not answer the first state within {:?}",
        run.cfg.startup_timeout
    )
}

/// Lockstep: waits until the standby of `swap` for group `g` has published (it answers every
/// state it sees), or until the manager withdraws the swap (a Detach after the standby
/// died, another Activate). Returns whether the standby is ready within the startup timeout;
/// the caller checks that the swap is still pending.
pub fn for_standby(run: &mut Run<'_>, g: usize, swap: PendingSwap) -> Result<bool> {
    // Before state `tick`: every answer to an earlier one is in, or late and stale.
    let tick = run.tick;
    let due = Due {
        oldest: tick,
        takeover_at: None,
    };
    let stamps = Stamps {
        published_ns: run.published_ns,
        waiting_since_ns: None,
    };
    let deadline = Instant::now() + run.cfg.startup_timeout;
    let ready = until(run, deadline, (tick, WaitReason::Standby), |run| {
        run.take_control()?;
        run.take_commands(due, stamps)?;
        run.beat.status.waiting_groups = GroupSet::one(g).to_wire();
        let gate = &run.intake.groups[g];
        Ok(gate.pending != Some(swap) || gate.newest_epoch_seen >= swap.epoch)
    });
    run.beat.status.waiting_groups = 0;
    ready
}

/// Before tick 0: waits until every group's controller is there (one subscribed to state,
/// and one publishing on each group's command service), so that no tick is lost at start-up.
/// Why not, if one is still missing after `timeout` (the run then ends at tick 0, its
/// summary written, and the sim fails with that reason).
pub fn for_controller(
    ports: &SimPorts,
    beat: &mut Heartbeat,
    intake: &Intake<'_>,
    timeout: Duration,
) -> Result<Option<String>> {
    let deadline = Instant::now() + timeout;
    beat.status.waiting_groups = ports.controllers_missing().to_wire();
    beat.waiting(ports, 0, WaitReason::ControllerConnect)?;
    loop {
        let missing = ports.controllers_missing();
        beat.status.waiting_groups = missing.to_wire();
        if missing.is_empty() {
            break;
        }
        ports.serve_description();
        beat.keep_alive(ports, 0, WaitReason::ControllerConnect)?;
        if shutdown::requested().is_some() {
            return Ok(None); // the loop's first tick ends the run as interrupted
        }
        if Instant::now() >= deadline {
            if intake.groups.len() == 1 {
                return Ok(Some(format!("no controller connected within {timeout:?}")));
            }
            return Ok(Some(format!(
                "no controller of group {} connected within {timeout:?}",
                intake.describe(missing)
            )));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    beat.status.waiting_groups = 0;
    Ok(None)
}
