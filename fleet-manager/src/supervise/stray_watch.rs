//! The processes the run's children left behind (see [`crate::strays`]), stopped and named in
//! `events.jsonl` (`stray-stopped`) and on the terminal.

use fleet_protocol::event_kind::EventKind;
use std::time::Instant;

use serde_json::json;

use super::timing::STRAY_SWEEP_EVERY;
use super::{notice, Supervisor};
use crate::strays;

impl Supervisor<'_> {
    /// Stops the adopted processes that are not the run's (every child but `sim` and the
    /// controllers), if `due`, and names every stray stopped since the last call.
    pub(super) fn stop_strays(&mut self, sim_pid: Option<u32>, last: &mut Instant, due: bool) {
        if due || last.elapsed() >= STRAY_SWEEP_EVERY {
            *last = Instant::now();
            let mut known = self.controller_pids();
            known.extend(sim_pid);
            strays::stop_adopted(&known);
        }
        for stray in strays::take() {
            let sim_time = self.status.sim_time;
            self.events.log(
                sim_time,
                EventKind::StrayStopped,
                json!({ "pid": stray.pid, "command": stray.command, "how": stray.how }),
            );
            notice(&stray.message());
        }
    }
}
