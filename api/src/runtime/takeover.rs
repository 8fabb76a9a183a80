//! Taking over mid-run: the new controller thaws its predecessor's handover (the state as of
//! the tick before its first), or rebuilds from the measured state.
//!
//! In lockstep the sim waits for the new controller's first answer, so the new controller
//! waits for the handover, up to [`HANDOVER_TIMEOUT`]. In realtime no tick waits: the new
//! controller looks for the handover for at most a quarter of a tick each tick and, until it
//! comes, answers *holding* its robots' motion (it commands the velocities they have), for at
//! most [`REALTIME_HANDOVER_WAIT`]; then it rebuilds. A predecessor that hangs while it
//! freezes therefore costs no deadline (the manager kills it, see the manager's retiring
//! limit).

use std::time::{Duration, Instant};

use anyhow::Result;
use fleet_protocol::scenario::Mode;
use fleet_protocol::wire::RobotCommand;
use tracing::info;

use super::handover::{Handover, Received};
use crate::args::Takeover;
use crate::{Controller, Tick};

/// How long a new controller in lockstep waits for its predecessor's frozen state.
pub const HANDOVER_TIMEOUT: Duration = Duration::from_secs(2);
/// How long a new controller in realtime holds its robots while it waits for the handover.
pub const REALTIME_HANDOVER_WAIT: Duration = Duration::from_millis(250);

/// A takeover waiting for the predecessor's handover.
pub struct Waiting {
    /// The tick whose state the handover must be of.
    of_tick: u64,
    since: Instant,
    held: bool,
}

/// What the new controller does at this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Now {
    /// Steps its controller, as every tick.
    Drive,
    /// Still waits for the handover: holds its robots' motion ([`hold`]).
    Hold,
}

/// Begins the takeover at `tick` (> 0): waiting for the handover, or — with
/// [`Takeover::Rebuild`] — rebuilt at once from the measured state (`None`: nothing to wait for).
pub fn begin(takeover: Takeover, controller: &mut impl Controller, tick: &Tick) -> Option<Waiting> {
    if takeover == Takeover::Handover {
        return Some(Waiting {
            of_tick: tick.tick - 1,
            since: Instant::now(),
            held: false,
        });
    }
    info!(
        tick = tick.tick,
        "no handover: rebuilding from the measured state"
    );
    controller.rebuild(tick);
    None
}

/// One tick of a takeover in progress (`waiting`, cleared once it is over): the handover
/// thawed, still awaited (hold), or given up (rebuild).
pub fn step(
    waiting: &mut Option<Waiting>,
    controller: &mut impl Controller,
    handover: &Handover,
    tick: &Tick,
) -> Result<Now> {
    let Some(w) = waiting.as_mut() else {
        return Ok(Now::Drive);
    };
    let timing = &tick.fleet.timing;
    let (budget, limit) = match timing.mode {
        Mode::Lockstep => (HANDOVER_TIMEOUT, HANDOVER_TIMEOUT),
        Mode::Realtime => (
            Duration::from_secs_f64(0.25 / f64::from(timing.control_hz.max(1))),
            REALTIME_HANDOVER_WAIT,
        ),
    };
    let budget = budget.min(limit.saturating_sub(w.since.elapsed()));
    let received = handover.thaw(controller, w.of_tick, budget)?;
    if received == Received::Pending && w.since.elapsed() < limit {
        if !std::mem::replace(&mut w.held, true) {
            info!(
                tick = tick.tick,
                "the handover has not come yet: holding the robots' motion meanwhile"
            );
        }
        return Ok(Now::Hold);
    }
    if received != Received::Thawed {
        info!(
            tick = tick.tick,
            waited_ms = w.since.elapsed().as_millis() as u64,
            "no handover: rebuilding from the measured state"
        );
        controller.rebuild(tick);
    }
    *waiting = None;
    Ok(Now::Drive)
}

/// Commands that hold each robot of the tick's group at the velocities it has (within its
/// limits, so that a hold is never counted as a clamped command).
pub fn hold(tick: &Tick, commands: &mut [RobotCommand]) {
    for (command, &robot) in commands.iter_mut().zip(&tick.group.robots) {
        let (s, p) = (&tick.states[robot], &tick.fleet.robots[robot].params);
        let v = s.v.clamp(-p.v_max, p.v_max);
        let omega = s.omega.clamp(-p.omega_max, p.omega_max);
        *command = RobotCommand::parking(v, omega, false);
    }
}
