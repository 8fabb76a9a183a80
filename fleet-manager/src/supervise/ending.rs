//! The end of a run's supervision: how it ended (in events.jsonl), its processes stopped in
//! order (the sim first, so that it writes its results), and what the manager reports.

use fleet_protocol::event_kind::EventKind;
use serde_json::json;

use super::run_loop::Polling;
use super::timing::STOP_GRACE;
use super::{remote_groups, GroupReport, Outcome, Report, Supervisor};
use crate::launch::ChildProcess;

impl Supervisor<'_> {
    /// The outcome as it stands once the sim's last words are in (it reports before it
    /// exits: whether a restart had taken over), logged unless the run finished.
    pub(super) fn settle(&mut self, outcome: Outcome) -> Outcome {
        self.take_status();
        let outcome = match (outcome, self.unfinished_restart()) {
            (Outcome::SimFinished, Some(why)) => Outcome::ControllerFailed(why),
            (outcome, _) => outcome,
        };
        let sim_time = self.status.sim_time;
        let (kind, fields) = match &outcome {
            Outcome::SimFinished => return outcome,
            Outcome::SimFailed(why) => (EventKind::SimFailed, json!({ "why": why })),
            Outcome::ControllerFailed(why) => (EventKind::ControllerFailed, json!({ "why": why })),
            Outcome::Interrupted(signal) => (EventKind::Interrupted, json!({ "signal": signal })),
        };
        self.events.log(sim_time, kind, fields);
        outcome
    }

    /// Stops the sim (unless it finished) and then the controllers; whatever they left
    /// behind is stopped, and named.
    pub(super) fn stop_all(
        &mut self,
        sim: &mut ChildProcess,
        outcome: &Outcome,
        polling: &mut Polling,
    ) {
        let finished = matches!(outcome, Outcome::SimFinished);
        if !finished {
            // The sim first: on SIGTERM it ends the run and writes the results so far (a
            // stopped sim is continued first, or the SIGTERM would wait for it).
            sim.signal(libc::SIGCONT);
            sim.stop(STOP_GRACE);
        }
        self.stop_controllers(finished);
        sim.try_exit();
        self.stop_strays(None, &mut polling.last_stray_sweep, true);
    }

    /// What the manager reports of the run that ended with `outcome`: per group, the
    /// resources, the programs, and the sim's last located events in events.jsonl.
    pub(super) fn report(&mut self, outcome: Outcome, polling: Polling) -> Report {
        let groups = self
            .groups
            .iter()
            .map(|g| GroupReport {
                name: g.name.clone(),
                restarts: g.core.restarts,
                remote: g.remote.clone(),
            })
            .collect::<Vec<_>>();
        let joins_refused = remote_groups(self.setup).then_some(self.joins_refused);
        // The sim has ended: its last located events (and the count of the rest) go in.
        polling.sim_events.finish(&mut self.events);
        Report {
            outcome,
            restarts: groups.iter().map(|g| g.restarts).sum(),
            groups,
            resources: polling.monitor.finish(),
            events_failed: self.events.failure(),
            programs: self
                .launches
                .iter()
                .map(|(e, l)| (*e, l.program.clone()))
                .collect(),
            joins_refused,
        }
    }
}
