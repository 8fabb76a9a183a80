//! Which incoming command samples the sim takes: which it refuses (another schema or layout,
//! another robot count, a tick not yet published: reported on the status), which it applies
//! (epoch, publisher, tick), and the switch between controller epochs at a live swap. The
//! applying itself (guard, wheels, watchdog, tracking) is the loop's (`run_loop/parts.rs`).

use std::collections::HashSet;

use fleet_protocol::results::{CommandJump, Ignored, SwapRecord};
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::{CommandHeader, Refusal, LAYOUT_FINGERPRINT, SCHEMA_VERSION};
use iceoryx2::identifiers::UniquePublisherId;
use tracing::{info, warn};

/// Counters of the run.
#[derive(Debug, Default, Clone)]
pub struct Counters {
    pub deadline_misses: u64,
    pub sim_overruns: u64,
    pub watchdog_stops: u64,
    pub commands_rejected: u64,
    pub commands_clamped: u64,
    pub ignored: Ignored,
}

/// A swap the manager asked for and that has not happened yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PendingSwap {
    pub epoch: u32,
    pub not_before_tick: u64,
}

/// Which answer the sim takes now: the context of one drain of the command service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Due {
    /// Answers to older ticks are stale (and a tick already applied is never applied again).
    pub oldest: u64,
    /// A lockstep wait for this tick's answer: a standby whose swap is due that answers this
    /// tick takes over there and then (how a restarted controller takes over while the sim
    /// waits for a dead one). None: a standby's answer only marks it ready.
    pub takeover_at: Option<u64>,
}

/// The gate of the command service: which samples are refused (and why, reported on the
/// status), which are applied (epoch, publisher, tick), and the switch between controller
/// epochs at a live swap. It applies nothing itself: [`Intake::admit`] says yes or no.
pub struct Intake<'a> {
    scenario: &'a ResolvedScenario,
    pub active_epoch: u32,
    pub newest_epoch_seen: u32,
    pub pending: Option<PendingSwap>,
    pub swaps: Vec<SwapRecord>,
    /// The swap in progress: its record waits for the new epoch's first applied sample.
    open_swap: Option<usize>,
    /// The newest tick whose answer was applied.
    pub last_tick: Option<u64>,
    /// The publisher whose samples the active epoch's are (pinned at its first applied one).
    active_origin: Option<UniquePublisherId>,
    /// The newest state tick published (none before tick 0): a later one is refused.
    pub newest_published: Option<u64>,
    /// The newest refusal: the epoch its sample claimed, and why ([`Refusal::None`]: none).
    pub refused: (u32, Refusal),
    /// Refusals already logged: once per epoch and reason.
    logged_refusals: HashSet<(u32, u32)>,
}

impl<'a> Intake<'a> {
    pub fn new(scenario: &'a ResolvedScenario, active_epoch: u32) -> Self {
        Self {
            scenario,
            active_epoch,
            newest_epoch_seen: 0,
            pending: None,
            swaps: Vec::new(),
            open_swap: None,
            last_tick: None,
            active_origin: None,
            newest_published: None,
            refused: (0, Refusal::None),
            logged_refusals: HashSet::new(),
        }
    }

    /// Why the sim refuses a sample outright, whatever its epoch: another schema version,
    /// another layout fingerprint, not one command per robot, or an answer to a tick the sim
    /// has not published. A sample that claims the active epoch from another publisher than
    /// the one that owns it is an impostor (ignored by epoch), not a refusal of that epoch.
    fn refusal(&self, h: &CommandHeader, payload_len: usize, origin: UniquePublisherId) -> Refusal {
        if h.schema_version != SCHEMA_VERSION {
            return Refusal::Schema;
        }
        if h.layout_fingerprint != LAYOUT_FINGERPRINT {
            return Refusal::Layout;
        }
        if h.epoch == self.active_epoch && self.active_origin.as_ref().is_some_and(|o| *o != origin)
        {
            return Refusal::None;
        }
        let n = self.scenario.robots.len();
        if h.robot_count as usize != n || payload_len != n {
            return Refusal::RobotCount;
        }
        if self.newest_published.is_none_or(|newest| h.tick > newest) {
            return Refusal::FutureTick;
        }
        Refusal::None
    }

    /// Counts a refused sample, keeps it as the newest refusal, and logs it once per epoch
    /// and reason.
    fn refuse(&mut self, h: &CommandHeader, why: Refusal, ignored: &mut Ignored) {
        match why {
            Refusal::None => return,
            Refusal::Schema => ignored.schema += 1,
            Refusal::Layout => ignored.layout += 1,
            Refusal::RobotCount => ignored.robot_count += 1,
            Refusal::FutureTick => ignored.future_tick += 1,
        }
        self.refused = (h.epoch, why);
        if self.logged_refusals.insert((h.epoch, why as u32)) {
            warn!(
                epoch = h.epoch,
                schema_version = h.schema_version,
                layout_fingerprint = format!("{:#018x}", h.layout_fingerprint),
                robot_count = h.robot_count,
                tick = h.tick,
                newest_published = ?self.newest_published,
                "refusing the command samples of epoch {}: {} (this sim: schema {SCHEMA_VERSION}, \
                 layout fingerprint {LAYOUT_FINGERPRINT:#018x}, {} robots)",
                h.epoch,
                why.as_str(),
                self.scenario.robots.len()
            );
        }
    }

    /// Whether the sample with header `h` (of `payload_len` commands, from `origin`) is the
    /// answer to apply now: not refused (right schema, layout, robot count, a published
    /// tick), the right epoch and publisher, and a tick not older than `due.oldest` nor
    /// already applied. Anything else is counted in `ignored` by reason (a standby's samples
    /// only mark it as ready, or take over at `due.takeover_at`).
    pub fn admit(
        &mut self,
        h: &CommandHeader,
        payload_len: usize,
        origin: UniquePublisherId,
        due: Due,
        ignored: &mut Ignored,
    ) -> bool {
        let why = self.refusal(h, payload_len, origin);
        if why != Refusal::None {
            self.refuse(h, why, ignored);
            return false;
        }
        if h.epoch != self.active_epoch {
            let Some(standby) = self.pending.filter(|p| p.epoch == h.epoch) else {
                ignored.epoch += 1;
                return false;
            };
            self.newest_epoch_seen = self.newest_epoch_seen.max(h.epoch);
            match due.takeover_at {
                Some(at) if at >= standby.not_before_tick && h.tick == at => self.switch(at),
                _ => return false,
            }
        }
        // The first publisher to answer under the active epoch owns it; another publisher
        // claiming that epoch is an impostor.
        if self.active_origin.is_some_and(|owner| owner != origin) {
            ignored.epoch += 1;
            return false;
        }
        self.newest_epoch_seen = self.newest_epoch_seen.max(h.epoch);
        let fresh = self.last_tick.is_none_or(|last| h.tick > last);
        if h.tick < due.oldest || !fresh {
            ignored.tick += 1;
            return false;
        }
        self.last_tick = Some(h.tick);
        self.active_origin = Some(origin);
        true
    }

    /// The answer to `tick` admitted last has been applied, changing the commands by at most
    /// `jump`: the first one of a new epoch closes its swap's record.
    pub fn applied(&mut self, tick: u64, jump: CommandJump) {
        if let Some(i) = self.open_swap.take() {
            let swap = &mut self.swaps[i];
            swap.missed_ticks = tick.saturating_sub(swap.at_tick);
            swap.max_command_jump = jump;
        }
    }

    /// Whether the pending swap is due at `tick` (its tick reached), and whether its standby
    /// is ready (has published).
    pub fn swap_due(&self, tick: u64) -> Option<(PendingSwap, bool)> {
        self.pending
            .filter(|p| tick >= p.not_before_tick)
            .map(|p| (p, self.newest_epoch_seen >= p.epoch))
    }

    /// Switches to the pending epoch from `tick` on.
    pub fn switch(&mut self, tick: u64) {
        let Some(p) = self.pending.take() else { return };
        info!(
            tick,
            from = self.active_epoch,
            to = p.epoch,
            "switching controller epoch"
        );
        self.swaps.push(SwapRecord {
            at_tick: tick,
            at_s: tick as f64 * self.scenario.timing.control_dt(),
            from_epoch: self.active_epoch,
            to_epoch: p.epoch,
            missed_ticks: 0,
            max_command_jump: CommandJump::default(),
            ..Default::default()
        });
        self.open_swap = Some(self.swaps.len() - 1);
        self.active_epoch = p.epoch;
        self.active_origin = None;
        // The new epoch answers from this tick: an older answer of it is not due.
        self.last_tick = tick.checked_sub(1);
    }
}
