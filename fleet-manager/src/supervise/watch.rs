//! The loop's side of the groups' supervision, each poll: every group is watched by its host
//! (`host.rs`). A local group's (`local_host.rs`) is here: what it polled (the sim's word
//! on the group, its processes' exits, the sim's refusals) goes into the group's
//! [`GroupCore`] as events with the time, and the actions that come out are performed
//! (`perform.rs`). The decisions are the core's (`supervise/core`).

use std::time::Instant;

use super::core::{Event, Seen};
use super::group;
use super::host::Link;
use super::Supervisor;

impl Supervisor<'_> {
    /// Each group by its host, in the scenario's order: what happened to it into its core,
    /// and the actions out performed. An error ends the run (why).
    pub(super) fn watch_groups(&mut self, mut link: Link) -> Result<(), String> {
        for g in 0..self.groups.len() {
            let host = self.groups[g].host;
            host.watch(self, g, link.as_deref_mut())?;
        }
        Ok(())
    }

    /// A local group's poll: process exits, promotion of a standby the sim switched to,
    /// hung, refused and failed controllers, and a restart that is due.
    pub(super) fn watch_group(&mut self, g: usize) -> Result<(), String> {
        let now = Instant::now();
        self.watch_retiring(g, now);
        for event in self.polled(g) {
            self.groups[g].core.on(now, event);
        }
        let others_drive = group::others_drive(&self.groups, g);
        let actions = self.groups[g].core.poll(now, others_drive);
        // The failure reported last, which the actions after it quote.
        let mut why = String::new();
        for action in actions {
            self.perform(g, action, &mut why)?;
        }
        Ok(())
    }

    /// What the loop sees of group `g` now: the sim's word, and for its controller in charge
    /// and its standby, an exit and a refusal of their samples.
    fn polled(&mut self, g: usize) -> Vec<Event> {
        let seen = Seen {
            sim_active: self.seen(g).active_epoch(),
            watchdog: self.seen(g).watchdog(),
            run_ending: self.run_ending(),
            tick: self.status.tick,
        };
        let mut events = vec![Event::Status(seen)];
        let group = &mut self.groups[g];
        let children = group
            .active
            .iter_mut()
            .map(|(e, c)| (*e, c))
            .chain(group.standby.iter_mut().map(|s| (s.epoch, &mut s.child)));
        let mut epochs = Vec::new();
        for (epoch, child) in children {
            if let Some(status) = child.try_exit() {
                let clean = status.success();
                events.push(Event::Exited { epoch, clean });
            }
            epochs.push(epoch);
        }
        for epoch in epochs {
            if let Some(refusal) = self.refusal_of(epoch) {
                events.push(Event::Refused { epoch, refusal });
            }
        }
        events
    }
}
