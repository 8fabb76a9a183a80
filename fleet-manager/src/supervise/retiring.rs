//! The controllers a swap retired, handing over to their successors: each is watched until
//! it exits (or, past [`RETIRE_LIMIT`], is killed), and the `fleet swap` that retired it is
//! answered once its successor is past its probation.

use std::time::{Duration, Instant};

use fleet_protocol::event_kind::EventKind;
use serde_json::json;

use super::core::PROBATION;
use super::group::{Retiring, RETIRE_LIMIT};
use super::swap_server::answer;
use super::{failure, notice, Supervisor};
use crate::launch::describe;

impl Supervisor<'_> {
    /// The controllers of group `g` that a swap retired: one that exited is gone, and the
    /// `fleet swap` that retired it is answered once its successor is past [`PROBATION`]; one
    /// still there past [`RETIRE_LIMIT`] is killed, and the swap's handover counts as lost.
    pub(super) fn watch_retiring(&mut self, g: usize, now: Instant) {
        let group = &mut self.groups[g];
        let on_probation = group
            .core
            .probation
            .filter(|p| now.saturating_duration_since(p.since) < PROBATION)
            .map(|p| p.epoch);
        let retiring = std::mem::take(&mut group.retiring);
        for mut r in retiring {
            if r.outcome.is_none() {
                r.outcome = self.retiring_outcome(g, &mut r);
            }
            match (&r.outcome, on_probation == Some(r.successor)) {
                (Some(message), false) => {
                    if let Some(reply) = r.reply.take() {
                        answer(reply, true, r.epoch, r.successor, r.at_tick, message);
                    }
                }
                _ => self.groups[g].retiring.push(r),
            }
        }
    }

    /// How a retiring controller's handover went, once it has exited (or, past
    /// [`RETIRE_LIMIT`], been killed).
    fn retiring_outcome(&mut self, g: usize, r: &mut Retiring) -> Option<String> {
        match r.child.try_exit() {
            Some(status) if status.success() => Some("swapped".to_owned()),
            Some(status) => {
                let why = failure(&r.child, status);
                self.event(
                    g,
                    EventKind::RetiredControllerFailed,
                    json!({ "epoch": r.epoch, "why": why }),
                );
                Some(format!(
                    "swapped, but the handover may be lost: the old controller (epoch {}) \
                     {} while it handed over",
                    r.epoch,
                    describe(status)
                ))
            }
            None if r.since.elapsed() > RETIRE_LIMIT => {
                r.child.signal(libc::SIGKILL);
                r.child.wait_or_kill(Duration::from_secs(1));
                let why = format!(
                    "the old controller {} (epoch {}) had not handed over and exited {:.0} s \
                     after the swap: killed; the handover was lost, and epoch {} rebuilt its \
                     state from the measured state",
                    r.child.label,
                    r.epoch,
                    RETIRE_LIMIT.as_secs_f64(),
                    r.successor
                );
                self.event(
                    g,
                    EventKind::RetiredControllerKilled,
                    json!({ "epoch": r.epoch, "why": why }),
                );
                let group = self.groups[g].named(self.several());
                notice(&format!("fleet: warning: {group}{why}"));
                Some(format!("swapped, but {why}"))
            }
            None => None,
        }
    }
}
