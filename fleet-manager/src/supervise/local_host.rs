//! The host of a local group: its controllers are processes of this machine, started,
//! watched and killed here (`watch.rs` feeds the core, `perform.rs` performs its actions,
//! `retiring.rs` watches the controllers a swap retired).

use std::time::Instant;

use anyhow::Result;
use fleet_protocol::event_kind::EventKind;
use fleet_protocol::results::RemoteResult;
use fleet_protocol::scenario::ControllerProgram;
use serde_json::json;

use super::core::{Event, GroupCore};
use super::errors::SwapError;
use super::host::{GroupHost, Link};
use super::{Purpose, Supervisor, Takeover};

/// Processes here, beside the sim.
pub(super) struct LocalProcesses;

impl GroupHost for LocalProcesses {
    fn new_result(&self) -> Option<RemoteResult> {
        None
    }

    fn start_first(&self, sup: &mut Supervisor, g: usize, epoch: u32) -> Result<()> {
        let first = sup.spawn_controller(epoch, Takeover::Handover)?;
        let program = sup.program_of(epoch).to_json();
        let fields = json!({ "epoch": epoch, "pid": first.pid(), "program": program });
        sup.event(g, EventKind::ControllerStarted, fields);
        sup.groups[g].active = Some((epoch, first));
        sup.groups[g]
            .core
            .on(Instant::now(), Event::Started { epoch });
        Ok(())
    }

    /// Its processes' exits, the sim's word and refusals; the error names the group when the
    /// run has several.
    fn watch(&self, sup: &mut Supervisor, g: usize, _: Link) -> Result<(), String> {
        sup.watch_group(g)
            .map_err(|why| format!("{}{why}", sup.groups[g].named(sup.several())))
    }

    /// A process started here (the swap's program was resolved here already).
    fn bring_in_swap(
        &self,
        sup: &mut Supervisor,
        _: Link,
        epoch: u32,
        purpose: Purpose,
        _named: Option<ControllerProgram>,
        not_before_tick: u64,
    ) -> Result<(), SwapError> {
        sup.bring_in(epoch, purpose, Takeover::Handover, not_before_tick)?;
        Ok(())
    }

    /// A local group's restart is the core's own (its backoff, then `StartRestart`).
    fn waits_for_restart(&self, _: &GroupCore) -> bool {
        false
    }
}
