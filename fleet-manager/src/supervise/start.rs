//! The start of a run's supervision: the manager's ports and event log, and each local
//! group's first controller (a remote group's is its join's, `remote_link.rs`).

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{Context, Result};
use fleet_protocol::event_kind::EventKind;
use fleet_protocol::services;
use iceoryx2::node::Node;
use serde_json::json;

use super::core::{Event, Rules};
use super::events::EventLog;
use super::group::GroupSup;
use super::status::StatusFeed;
use super::{epoch_scenario, RunSetup, Supervisor, Takeover};

impl<'a> Supervisor<'a> {
    /// The supervision of `setup`'s run on `node`: its status feed, control publisher and
    /// `events.jsonl`, every group waiting for its first controller.
    pub(super) fn open(setup: &'a RunSetup<'a>, node: &Node<services::Ipc>) -> Result<Self> {
        let feed = StatusFeed::open(node, setup.scenario.robots.len())?;
        let control = services::control_service(node)?
            .publisher_builder()
            .create()
            .with_context(|| format!("{}: cannot create publisher", services::CONTROL_SERVICE))?;
        let rules = Rules::new(&setup.scenario.supervision, setup.startup_timeout);
        let groups = setup.scenario.groups.iter().enumerate();
        Ok(Self {
            setup,
            events: EventLog::create(&setup.out_dir.join("events.jsonl"))?,
            control,
            request_id: 0,
            next_epoch: setup.scenario.groups.len() as u32 + 1,
            groups: groups
                .map(|(i, g)| GroupSup::new(i, &g.name, g.host, rules))
                .collect(),
            status: Default::default(),
            feed,
            launches: BTreeMap::new(),
            ncpu: std::thread::available_parallelism().map_or(1, |n| n.get()),
            joins_refused: 0,
            sim_ran: false,
        })
    }

    /// Each group's first epoch (g + 1) from the run's frozen scenario; a local group's
    /// controller started under it.
    pub(super) fn start_first_controllers(&mut self) -> Result<()> {
        for g in 0..self.groups.len() {
            let epoch = g as u32 + 1;
            let launch = epoch_scenario::first_launch(self.setup, g)?;
            self.launches.insert(epoch, launch);
            if !self.groups[g].host.is_local() {
                continue; // the bridge's (supervise/remote.rs)
            }
            let first = self.spawn_controller(epoch, Takeover::Handover)?;
            let program = self.program_of(epoch).to_json();
            let fields = json!({ "epoch": epoch, "pid": first.pid(), "program": program });
            self.event(g, EventKind::ControllerStarted, fields);
            self.groups[g].active = Some((epoch, first));
            self.groups[g]
                .core
                .on(Instant::now(), Event::Started { epoch });
        }
        Ok(())
    }
}
