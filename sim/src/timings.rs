//! The run's per-tick timings, in microseconds: the state → commands round trip, realtime's
//! tick jitter, the sim's own time (its physics and the rest of its work) and the controller's
//! own time as it reports it. Each is a series kept whole and reduced to percentiles at the end.

/// Series reserve at most this many entries up front, whatever the duration (a longer run
/// grows them).
const RESERVE_TICKS: u64 = 1 << 20;

pub struct Timings {
    /// Publishing state k → holding commands k (each applied answer).
    pub round_trip_us: Vec<f64>,
    /// Realtime: how late each tick started against its wall-clock slot.
    pub tick_jitter_us: Vec<f64>,
    /// The sim's own time on each control tick: the states read out (with the clearance
    /// sample), judged and published, the CSV row and the recording handed off, the physics
    /// steps — everything but waiting for commands.
    pub sim_us: Vec<f64>,
    /// The controller's own time on each applied answer (its header's `compute_ns`; answers
    /// that say 0, nothing, are left out).
    pub controller_us: Vec<f64>,
    /// Per controller group, with several (with one, its series are the totals above).
    pub groups: Vec<GroupTimings>,
}

/// One group's round trips and controller times (µs).
#[derive(Debug, Default)]
pub struct GroupTimings {
    pub round_trip_us: Vec<f64>,
    pub controller_us: Vec<f64>,
}

/// When the sim published the state that a sample answers, and when it began to wait for
/// the answer (none: it was busy, and takes what sat in its queue).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamps {
    pub published_ns: u64,
    pub waiting_since_ns: Option<u64>,
}

impl Timings {
    /// Series for a run of `ticks` control ticks; per group when `groups` > 1.
    pub fn new(ticks: u64, realtime: bool, groups: usize) -> Self {
        let reserve = ticks.min(RESERVE_TICKS) as usize + 1;
        Self {
            round_trip_us: Vec::with_capacity(reserve),
            tick_jitter_us: Vec::with_capacity(if realtime { reserve } else { 0 }),
            sim_us: Vec::with_capacity(reserve),
            controller_us: Vec::with_capacity(reserve),
            groups: if groups > 1 {
                (0..groups)
                    .map(|_| GroupTimings {
                        round_trip_us: Vec::with_capacity(reserve),
                        controller_us: Vec::with_capacity(reserve),
                    })
                    .collect()
            } else {
                Vec::new()
            },
        }
    }

    /// Group `g`'s applied answer: its round trip (as [`Timings::round_trip`]) and the
    /// controller's own time, into the totals and (with several groups) the group's series.
    pub fn answer(
        &mut self,
        g: usize,
        stamps: Stamps,
        sent_at_ns: u64,
        now_ns: u64,
        compute_ns: u32,
    ) {
        let trip = self.round_trip(stamps, sent_at_ns, now_ns);
        let own = self.controller(compute_ns);
        if let Some(group) = self.groups.get_mut(g) {
            group.round_trip_us.push(trip);
            group.controller_us.extend(own);
        }
    }

    /// The controller's own time on an applied answer, as its header says (0: it does not);
    /// returns what it noted.
    pub fn controller(&mut self, compute_ns: u32) -> Option<f64> {
        let us = (compute_ns > 0).then(|| f64::from(compute_ns) / 1e3);
        self.controller_us.extend(us);
        us
    }

    /// The round trip of a sample sent at `sent_at_ns` and taken at `now_ns`: held since it was
    /// sent if it arrived while the sim was busy; since now if the sim was already waiting
    /// (then the wake-up is part of the round trip). Returns it (µs).
    pub fn round_trip(&mut self, stamps: Stamps, sent_at_ns: u64, now_ns: u64) -> f64 {
        let held = match stamps.waiting_since_ns {
            Some(since) if sent_at_ns >= since => now_ns,
            _ => sent_at_ns.max(stamps.published_ns),
        };
        let us = held.saturating_sub(stamps.published_ns) as f64 / 1e3;
        self.round_trip_us.push(us);
        us
    }
}
