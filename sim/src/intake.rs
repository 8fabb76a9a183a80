//! Which incoming command samples the sim takes: which it refuses (another schema or layout,
//! another robot count than the group's, a tick not yet published: reported on the status),
//! which it applies (the group's epoch, publisher, tick), the switch between controller
//! epochs of a group at a live swap, and the manager's requests (activate an epoch of a group,
//! detach a group). Each controller group has its own gate ([`GroupGate`]); the applying itself
//! (guard, wheels, watchdog, tracking) is the loop's (`run_loop/apply.rs`).

mod gate;
#[cfg(test)]
mod tests;

use std::collections::HashSet;

use fleet_protocol::group_set::GroupSet;
use fleet_protocol::results::{CommandJump, Ignored, SwapRecord};
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::{
    CommandHeader, ControlKind, ControlRequest, Refusal, LAYOUT_FINGERPRINT, MAX_GROUPS,
    SCHEMA_VERSION,
};
use iceoryx2::identifiers::UniquePublisherId;
use tracing::{info, warn};

pub use gate::{GroupGate, PendingSwap};

/// One group's counters.
#[derive(Debug, Default, Clone, Copy)]
pub struct GroupCounters {
    pub deadline_misses: u64,
    pub watchdog_stops: u64,
}

/// Counters of the run (totals), and per group.
#[derive(Debug, Default, Clone)]
pub struct Counters {
    pub deadline_misses: u64,
    pub sim_overruns: u64,
    pub watchdog_stops: u64,
    pub commands_rejected: u64,
    pub commands_clamped: u64,
    pub ignored: Ignored,
    /// By group index.
    pub groups: Vec<GroupCounters>,
}

impl Counters {
    pub fn new(groups: usize) -> Self {
        Self {
            groups: vec![GroupCounters::default(); groups],
            ..Default::default()
        }
    }

    /// Realtime, at the start of tick `tick + 1`: a deadline miss of each attached group
    /// whose answer to `tick` is not there. A detached group owes none: its controller is
    /// down (the watchdog holds its robots stopped, and the manager restarts it). Returns the
    /// groups that missed.
    pub fn deadline_missed<O: Copy + Eq>(&mut self, intake: &Intake<'_, O>, tick: u64) -> GroupSet {
        let late = intake.missing(tick);
        for (g, counters) in self.groups.iter_mut().enumerate() {
            if late.contains(g) {
                self.deadline_misses += 1;
                counters.deadline_misses += 1;
            }
        }
        late
    }

    /// A watchdog stop of a robot of group `g`.
    pub fn watchdog_stop(&mut self, g: usize) {
        self.watchdog_stops += 1;
        self.groups[g].watchdog_stops += 1;
    }
}

/// Which answer the sim takes now: the context of one drain of the command services.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Due {
    /// Answers to older ticks are stale (and a tick already applied is never applied again).
    pub oldest: u64,
    /// A lockstep wait for this tick's answer: a standby whose swap is due that answers this
    /// tick takes over there and then (how a restarted controller takes over while the sim
    /// waits for a dead one). None: a standby's answer only marks it ready.
    pub takeover_at: Option<u64>,
}

/// What a manager request did ([`Intake::control`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Controlled {
    /// Nothing (a repeat, another schema, an unknown kind or group, a stale Detach).
    Nothing,
    /// An epoch of group `g` activated (or a pending one withdrawn).
    Activated(usize),
    /// Group `g` detached: its robots are to be stopped.
    Detached(usize),
}

/// The gates of the command services: which samples are refused (and why, reported on the
/// status), which are applied (group, epoch, publisher, tick), and the switch between a
/// group's controller epochs at a live swap. It applies nothing itself: [`Intake::admit`]
/// says yes or no. `O` is a publisher's identity.
pub struct Intake<'a, O = UniquePublisherId> {
    scenario: &'a ResolvedScenario,
    /// By group index, in the scenario's order.
    pub groups: Vec<GroupGate<O>>,
    /// Every group's swaps, in the order they happened.
    pub swaps: Vec<SwapRecord>,
    /// The newest state tick published (none before tick 0): a later one is refused.
    pub newest_published: Option<u64>,
    /// The newest refusal: the epoch its sample claimed, and why ([`Refusal::None`]: none).
    pub refused: (u32, Refusal),
    /// Refusals already logged: once per epoch and reason.
    logged_refusals: HashSet<(u32, u32)>,
    /// The newest manager request for a group the run does not have (logged once).
    last_request: u64,
}

impl<'a, O: Copy + Eq> Intake<'a, O> {
    /// Group g's first epoch is `first_epoch + g` (with `--epoch 1`: g + 1).
    pub fn new(scenario: &'a ResolvedScenario, first_epoch: u32) -> Self {
        let groups = scenario
            .groups
            .iter()
            .enumerate()
            .map(|(g, group)| {
                GroupGate::new(
                    &group.name,
                    group.robots.len(),
                    first_epoch.saturating_add(g as u32),
                )
            })
            .collect();
        Self {
            scenario,
            groups,
            swaps: Vec::new(),
            newest_published: None,
            refused: (0, Refusal::None),
            logged_refusals: HashSet::new(),
            last_request: 0,
        }
    }

    /// Why the sim refuses a sample on group `g`'s service outright, whatever its epoch:
    /// another schema version, another layout fingerprint, not one command per robot of the
    /// group, or an answer to a tick the sim has not published. A sample that claims the
    /// active epoch from another publisher than the one that owns it is an impostor (ignored
    /// by epoch), not a refusal of that epoch.
    fn refusal(&self, g: usize, h: &CommandHeader, payload_len: usize, origin: O) -> Refusal {
        if h.schema_version != SCHEMA_VERSION {
            return Refusal::Schema;
        }
        if h.layout_fingerprint != LAYOUT_FINGERPRINT {
            return Refusal::Layout;
        }
        let gate = &self.groups[g];
        if h.epoch == gate.active_epoch && gate.active_origin.is_some_and(|o| o != origin) {
            return Refusal::None;
        }
        // Another group's epoch on this group's service is not that epoch's fault (its own
        // controller publishes on its own service): ignored by epoch, never a refusal that
        // would name the other group's controller.
        if self.of_another_group(g, h.epoch) {
            return Refusal::None;
        }
        let n = gate.robots;
        if h.robot_count as usize != n || payload_len != n {
            return Refusal::RobotCount;
        }
        if self.newest_published.is_none_or(|newest| h.tick > newest) {
            return Refusal::FutureTick;
        }
        Refusal::None
    }

    /// Whether `epoch` is in charge of, or being brought in for, a group other than `g`.
    fn of_another_group(&self, g: usize, epoch: u32) -> bool {
        self.groups.iter().enumerate().any(|(other, gate)| {
            other != g
                && (gate.active_epoch == epoch || gate.pending.is_some_and(|p| p.epoch == epoch))
        })
    }

    /// Counts a refused sample, keeps it as the newest refusal, and logs it once per epoch
    /// and reason.
    fn refuse(&mut self, g: usize, h: &CommandHeader, why: Refusal, ignored: &mut Ignored) {
        match why {
            Refusal::None => return,
            Refusal::Schema => ignored.schema += 1,
            Refusal::Layout => ignored.layout += 1,
            Refusal::RobotCount => ignored.robot_count += 1,
            Refusal::FutureTick => ignored.future_tick += 1,
            Refusal::StaleTick => ignored.tick += 1,
        }
        self.refused = (h.epoch, why);
        if self.logged_refusals.insert((h.epoch, why as u32)) {
            let gate = &self.groups[g];
            warn!(
                epoch = h.epoch,
                group = %gate.name,
                schema_version = h.schema_version,
                layout_fingerprint = format!("{:#018x}", h.layout_fingerprint),
                robot_count = h.robot_count,
                tick = h.tick,
                newest_published = ?self.newest_published,
                "refusing the command samples of epoch {}: {} (this sim: schema {SCHEMA_VERSION}, \
                 layout fingerprint {LAYOUT_FINGERPRINT:#018x}, {} robots in group `{}`)",
                h.epoch,
                why.as_str(),
                gate.robots,
                gate.name
            );
        }
    }

    /// Whether the sample with header `h` (of `payload_len` commands, from `origin`), taken
    /// from group `g`'s command service, is the answer to apply now: not refused (right
    /// schema, layout, the group's robot count, a published tick), the group's epoch and
    /// publisher, and a tick not older than `due.oldest` nor already applied. Anything else is
    /// counted in `ignored` by reason (a standby's samples only mark it as ready, or take
    /// over at `due.takeover_at`; a detached group's active epoch is not applied).
    pub fn admit(
        &mut self,
        g: usize,
        h: &CommandHeader,
        payload_len: usize,
        origin: O,
        due: Due,
        ignored: &mut Ignored,
    ) -> bool {
        let why = self.refusal(g, h, payload_len, origin);
        if why != Refusal::None {
            self.refuse(g, h, why, ignored);
            return false;
        }
        let gate = &mut self.groups[g];
        if h.epoch != gate.active_epoch {
            let Some(standby) = gate.pending.filter(|p| p.epoch == h.epoch) else {
                ignored.epoch += 1;
                return false;
            };
            gate.newest_epoch_seen = gate.newest_epoch_seen.max(h.epoch);
            match due.takeover_at {
                Some(at) if at >= standby.not_before_tick && h.tick == at => self.switch(g, at),
                _ => return false,
            }
        }
        let gate = &mut self.groups[g];
        // The first publisher to answer under the active epoch owns it; another publisher
        // claiming that epoch is an impostor. A detached group's epoch went down: whatever
        // still comes from it is not applied (its robots stay stopped until an activation).
        if gate.detached || gate.active_origin.is_some_and(|owner| owner != origin) {
            ignored.epoch += 1;
            return false;
        }
        gate.newest_epoch_seen = gate.newest_epoch_seen.max(h.epoch);
        let fresh = gate.last_tick.is_none_or(|last| h.tick > last);
        if h.tick < due.oldest || !fresh {
            // The epoch's own publisher answering a tick it answered already (or an older
            // one) while a newer state is out is no late controller: it answers stale ticks
            // (a late one answers each state once, in order). Named at once, as a future tick.
            let owner = gate.active_origin == Some(origin);
            let newer_out = self.newest_published.is_some_and(|newest| h.tick < newest);
            if owner && !fresh && newer_out {
                self.refuse(g, h, Refusal::StaleTick, ignored);
            } else {
                ignored.tick += 1;
            }
            return false;
        }
        gate.last_tick = Some(h.tick);
        gate.active_origin = Some(origin);
        true
    }

    /// Group `g`'s answer to `tick` admitted last has been applied, changing its commands by
    /// at most `jump`: the first one of a new epoch closes its swap's record.
    pub fn applied(&mut self, g: usize, tick: u64, jump: CommandJump) {
        if let Some(i) = self.groups[g].open_swap.take() {
            let swap = &mut self.swaps[i];
            swap.missed_ticks = tick.saturating_sub(swap.at_tick);
            swap.max_command_jump = jump;
        }
    }

    /// Switches group `g` to its pending epoch from `tick` on.
    pub fn switch(&mut self, g: usize, tick: u64) {
        let gate = &mut self.groups[g];
        let Some(p) = gate.pending.take() else { return };
        info!(
            tick,
            group = %gate.name,
            from = gate.active_epoch,
            to = p.epoch,
            "switching controller epoch"
        );
        self.swaps.push(SwapRecord {
            at_tick: tick,
            at_s: tick as f64 * self.scenario.timing.control_dt(),
            from_epoch: gate.active_epoch,
            to_epoch: p.epoch,
            missed_ticks: 0,
            max_command_jump: CommandJump::default(),
            group: gate.name.clone(),
            ..Default::default()
        });
        gate.open_swap = Some(self.swaps.len() - 1);
        gate.active_epoch = p.epoch;
        gate.epochs.push(p.epoch);
        gate.active_origin = None;
        // The new epoch answers from this tick: an older answer of it is not due.
        gate.last_tick = tick.checked_sub(1);
    }

    /// Takes one manager request: activate an epoch of a group, or detach a group. A repeat
    /// (request ids increase; compared per group), another schema, an unknown kind or group
    /// changes nothing (an unknown group is logged once per request).
    pub fn control(&mut self, req: &ControlRequest) -> Controlled {
        if req.schema_version != SCHEMA_VERSION {
            return Controlled::Nothing;
        }
        let g = req.group as usize;
        let Some(gate) = self.groups.get_mut(g) else {
            if req.request_id <= self.last_request {
                return Controlled::Nothing;
            }
            self.last_request = req.request_id;
            warn!(
                group = req.group,
                epoch = req.epoch,
                groups = self.groups.len(),
                "ignoring a control request for group {}: the run has {} groups",
                req.group,
                self.groups.len()
            );
            return Controlled::Nothing;
        };
        if req.request_id <= gate.last_request {
            return Controlled::Nothing;
        }
        gate.last_request = req.request_id;
        match ControlKind::from_wire(req.kind) {
            Some(ControlKind::Activate) => {
                if gate.detached {
                    info!(group = %gate.name, epoch = req.epoch, "group attached again");
                }
                gate.activate(req.epoch, req.not_before_tick);
                Controlled::Activated(g)
            }
            Some(ControlKind::Detach) if gate.detach(req.epoch) => {
                warn!(
                    group = %gate.name,
                    epoch = gate.active_epoch,
                    "group detached: not waiting for it, its robots held stopped"
                );
                Controlled::Detached(g)
            }
            _ => Controlled::Nothing,
        }
    }

    /// The groups attached whose answer to `tick` has not been applied.
    pub fn missing(&self, tick: u64) -> GroupSet {
        self.mask(|gate| !gate.detached && !gate.answered(tick))
    }

    /// The groups a lockstep wait for `tick`'s answer waits for: the attached ones still
    /// [`missing`](Self::missing). When every group is detached there is nobody to pace the
    /// run: the wait is then for all of them, as without detaching (each tick waits up to
    /// `lockstep-timeout`, and an activation mid-wait takes over), so that a lockstep run does
    /// not race to its end while its only controller restarts.
    pub fn awaited(&self, tick: u64) -> GroupSet {
        if self.groups.iter().all(|gate| gate.detached) {
            self.mask(|gate| !gate.answered(tick))
        } else {
            self.missing(tick)
        }
    }

    /// The groups detached.
    pub fn detached(&self) -> GroupSet {
        self.mask(|gate| gate.detached)
    }

    fn mask(&self, pick: impl Fn(&GroupGate<O>) -> bool) -> GroupSet {
        self.groups
            .iter()
            .take(MAX_GROUPS)
            .enumerate()
            .filter(|(_, gate)| pick(gate))
            .map(|(g, _)| g)
            .collect()
    }

    /// Every group's active epoch (words past the group count are 0).
    pub fn active_epochs(&self) -> [u32; MAX_GROUPS] {
        let mut epochs = [0; MAX_GROUPS];
        for (e, gate) in epochs.iter_mut().zip(&self.groups) {
            *e = gate.active_epoch;
        }
        epochs
    }

    /// Every group's newest epoch seen.
    pub fn newest_epochs_seen(&self) -> [u32; MAX_GROUPS] {
        let mut epochs = [0; MAX_GROUPS];
        for (e, gate) in epochs.iter_mut().zip(&self.groups) {
            *e = gate.newest_epoch_seen;
        }
        epochs
    }

    /// The names of the groups in `mask`, with their active epochs:
    /// "`left` (epoch 1), `right` (epoch 2)".
    pub fn describe(&self, mask: GroupSet) -> String {
        self.groups
            .iter()
            .enumerate()
            .filter(|(g, _)| mask.contains(*g))
            .map(|(_, gate)| format!("`{}` (epoch {})", gate.name, gate.active_epoch))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
