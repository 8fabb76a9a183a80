//! One controller group's gate: the epoch in charge of its robots, the standby being brought
//! in, the newest tick of its answered, the publisher that owns its epoch, and whether the sim
//! waits for it at all (detached: no).

/// A swap the manager asked for and that has not happened yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PendingSwap {
    pub epoch: u32,
    pub not_before_tick: u64,
}

/// The state of one group's command service. `O` is the publisher's identity
/// (iceoryx2's `UniquePublisherId` in the sim).
#[derive(Debug, Clone)]
pub struct GroupGate<O> {
    /// Its name, as its command service (`fleet/commands/<name>`) and logs say it.
    pub name: String,
    /// Commands in each of its samples: one per robot of the group.
    pub robots: usize,
    /// The epoch whose commands drive its robots.
    pub active_epoch: u32,
    /// The highest epoch of this group from which a well-formed sample was seen.
    pub newest_epoch_seen: u32,
    pub pending: Option<PendingSwap>,
    /// Every epoch that was in charge of it, in order.
    pub epochs: Vec<u32>,
    /// Its swap in progress: the index of its record (in the run's swaps), which waits for
    /// the new epoch's first applied sample.
    pub open_swap: Option<usize>,
    /// The newest tick whose answer was applied.
    pub last_tick: Option<u64>,
    /// The publisher whose samples the active epoch's are (pinned at its first applied one).
    pub active_origin: Option<O>,
    /// Detached (`ControlKind::Detach`): the sim does not wait for it, and its robots stay
    /// stopped, until an epoch of it is activated.
    pub detached: bool,
    /// The id of the newest manager request applied to this group (ids increase per run; a
    /// repeat or an older one is not applied again). Per group, so that a request of one
    /// group resent after another group's newer one is still taken.
    pub last_request: u64,
}

impl<O> GroupGate<O> {
    pub fn new(name: &str, robots: usize, first_epoch: u32) -> Self {
        Self {
            name: name.to_owned(),
            robots,
            active_epoch: first_epoch,
            newest_epoch_seen: 0,
            pending: None,
            epochs: vec![first_epoch],
            open_swap: None,
            last_tick: None,
            active_origin: None,
            detached: false,
            last_request: 0,
        }
    }

    /// Whether its answer to `tick` has been applied.
    pub fn answered(&self, tick: u64) -> bool {
        self.last_tick == Some(tick)
    }

    /// Whether its pending swap is due at `tick` (its tick reached), and whether its standby
    /// is ready (has published).
    pub fn swap_due(&self, tick: u64) -> Option<(PendingSwap, bool)> {
        self.pending
            .filter(|p| tick >= p.not_before_tick)
            .map(|p| (p, self.newest_epoch_seen >= p.epoch))
    }

    /// The manager's Activate: `epoch` takes over from `not_before_tick` on. Activating the
    /// epoch already active withdraws a pending switch. Either way the group is attached.
    pub fn activate(&mut self, epoch: u32, not_before_tick: u64) {
        self.pending = (epoch != self.active_epoch).then_some(PendingSwap {
            epoch,
            not_before_tick,
        });
        self.detached = false;
    }

    /// The manager's Detach of `epoch` (0: whichever is active or pending). Returns whether
    /// it detached the group: a Detach of an epoch neither in charge nor pending is stale and
    /// changes nothing. The pending epoch counts: a restart that died before it took over was
    /// never in charge. A pending swap goes with it: its standby is down too (the manager
    /// kills a swap's standby when the controller it replaces fails), so it is never switched
    /// to nor waited for; the next Activate brings in the successor.
    pub fn detach(&mut self, epoch: u32) -> bool {
        let pending = self.pending.is_some_and(|p| p.epoch == epoch);
        if epoch != 0 && epoch != self.active_epoch && !pending {
            return false;
        }
        self.detached = true;
        self.pending = None;
        true
    }
}
