//! What the sim does with incoming command samples: which it refuses (another schema or
//! layout, another robot count, a tick not yet published: reported on the status), which it
//! applies (epoch, publisher, tick), the guard on each command, the watchdog, and the switch
//! between controller epochs at a live swap.

use std::collections::HashSet;
use std::time::Instant;

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::results::{CommandJump, Ignored, SwapRecord};
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::{
    CommandHeader, Refusal, RobotCommand, LAYOUT_FINGERPRINT, SCHEMA_VERSION,
};
use iceoryx2::identifiers::UniquePublisherId;
use tracing::{info, warn};

use crate::guard::{self, Verdict};
use crate::record::{Applied, TaskTracker};
use crate::world::FleetWorld;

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

pub struct Intake<'a> {
    pub scenario: &'a ResolvedScenario,
    pub world: FleetWorld,
    pub applied: Vec<Applied>,
    pub watchdog: Vec<bool>,
    pub tracker: TaskTracker,
    pub counters: Counters,
    pub active_epoch: u32,
    pub newest_epoch_seen: u32,
    pub pending: Option<PendingSwap>,
    pub swaps: Vec<SwapRecord>,
    /// The swap in progress: its record waits for the new epoch's first applied sample.
    open_swap: Option<usize>,
    pub last_tick: Option<u64>,
    /// The publisher whose samples the active epoch's are (pinned at its first applied one).
    active_origin: Option<UniquePublisherId>,
    pub last_fresh: Instant,
    pub rtt_us: Vec<f64>,
    /// The newest state tick published (none before tick 0): a later one is refused.
    pub newest_published: Option<u64>,
    /// The newest refusal: the epoch its sample claimed, and why ([`Refusal::None`]: none).
    pub refused: (u32, Refusal),
    /// Refusals already logged: once per epoch and reason.
    logged_refusals: HashSet<(u32, u32)>,
}

impl<'a> Intake<'a> {
    pub fn new(scenario: &'a ResolvedScenario, active_epoch: u32) -> Self {
        let n = scenario.robots.len();
        Self {
            scenario,
            world: FleetWorld::new(scenario),
            applied: vec![Applied::STOP; n],
            watchdog: vec![false; n],
            tracker: TaskTracker::new(n),
            counters: Counters::default(),
            active_epoch,
            newest_epoch_seen: 0,
            pending: None,
            swaps: Vec::new(),
            open_swap: None,
            last_tick: None,
            active_origin: None,
            last_fresh: Instant::now(),
            // Reserved for up to 2^20 ticks; a longer run grows it.
            rtt_us: Vec::with_capacity(scenario.total_ticks().min(1 << 20) as usize + 1),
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
    fn refuse(&mut self, h: &CommandHeader, why: Refusal) {
        let ignored = &mut self.counters.ignored;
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

    /// Applies `payload` if it is the answer the sim is waiting for: not refused (right schema,
    /// layout, robot count, a published tick), the right epoch and publisher, and a tick not
    /// older than `oldest` nor already applied. Anything else is counted by reason (a
    /// standby's samples only mark it as ready). With `due_tick`
    /// (lockstep), an answer for that tick from a standby whose swap is due switches to it
    /// there and then: that is how a restarted controller takes over while the sim waits.
    pub fn take(
        &mut self,
        h: &CommandHeader,
        payload: &[RobotCommand],
        origin: UniquePublisherId,
        oldest: u64,
        due_tick: Option<u64>,
        (published_ns, wait_started_ns): (u64, u64),
    ) {
        let why = self.refusal(h, payload.len(), origin);
        if why != Refusal::None {
            self.refuse(h, why);
            return;
        }
        if h.epoch != self.active_epoch {
            let Some(standby) = self.pending.filter(|p| p.epoch == h.epoch) else {
                self.counters.ignored.epoch += 1;
                return;
            };
            self.newest_epoch_seen = self.newest_epoch_seen.max(h.epoch);
            match due_tick {
                Some(due) if due >= standby.not_before_tick && h.tick == due => self.switch(due),
                _ => return,
            }
        }
        // The first publisher to answer under the active epoch owns it; another publisher
        // claiming that epoch is an impostor.
        match self.active_origin {
            Some(owner) if owner != origin => {
                self.counters.ignored.epoch += 1;
                return;
            }
            _ => {}
        }
        self.newest_epoch_seen = self.newest_epoch_seen.max(h.epoch);
        let fresh = self.last_tick.is_none_or(|last| h.tick > last);
        if h.tick < oldest || !fresh {
            self.counters.ignored.tick += 1;
            return;
        }
        let dt = self.scenario.timing.control_dt();
        let mut jump = CommandJump::default();
        for (i, (cmd, spec)) in payload.iter().zip(&self.scenario.robots).enumerate() {
            let ((v, omega), verdict) = guard::check(cmd, &spec.params);
            match verdict {
                Verdict::Applied => {}
                Verdict::Rejected => self.counters.commands_rejected += 1,
                Verdict::Clamped => self.counters.commands_clamped += 1,
            }
            let before = self.applied[i];
            jump.v = jump.v.max((v - before.v).abs());
            jump.omega = jump.omega.max((omega - before.omega).abs());
            self.world.set_command(i, v, omega);
            self.applied[i] = Applied {
                v,
                omega,
                ref_x: cmd.ref_x,
                ref_y: cmd.ref_y,
            };
            self.watchdog[i] = false;
            self.tracker
                .report_command(i, cmd, &self.applied[i], h.tick as f64 * dt);
        }
        if let Some(i) = self.open_swap.take() {
            let swap = &mut self.swaps[i];
            swap.missed_ticks = h.tick.saturating_sub(swap.at_tick);
            swap.max_command_jump = jump;
        }
        // Held since it was sent if it arrived while the sim was busy; since now if the sim
        // was already waiting (then the wake-up is part of the round trip).
        let now = monotonic_ns();
        let held = if h.sent_at_ns >= wait_started_ns {
            now
        } else {
            h.sent_at_ns.max(published_ns)
        };
        self.rtt_us
            .push(held.saturating_sub(published_ns) as f64 / 1e3);
        self.last_tick = Some(h.tick);
        self.last_fresh = Instant::now();
        self.active_origin = Some(origin);
    }

    /// Stops every robot's wheels: no fresh command arrived in time.
    pub fn stop_all(&mut self) {
        for i in 0..self.applied.len() {
            if !self.watchdog[i] {
                self.counters.watchdog_stops += 1;
                self.watchdog[i] = true;
            }
            self.world.set_command(i, 0.0, 0.0);
            self.applied[i] = Applied::STOP;
        }
    }

    pub fn watchdog_active(&self) -> bool {
        self.watchdog.iter().any(|w| *w)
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
