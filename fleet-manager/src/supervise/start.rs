//! The start of a run's supervision: the manager's ports and event log, and each group's
//! first controller, by its host (a remote group's is its join's, `remote_link.rs`).

use std::collections::BTreeMap;

use anyhow::{Context, Result};
use fleet_protocol::services;
use iceoryx2::node::Node;

use super::core::Rules;
use super::events::EventLog;
use super::group::GroupSup;
use super::status::StatusFeed;
use super::{epoch_scenario, RunSetup, Supervisor};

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

    /// Each group's first epoch (g + 1) from the run's frozen scenario, its controller
    /// started under it by the group's host (a join starts its own when it connects).
    pub(super) fn start_first_controllers(&mut self) -> Result<()> {
        for g in 0..self.groups.len() {
            let epoch = g as u32 + 1;
            let launch = epoch_scenario::first_launch(self.setup, g)?;
            self.launches.insert(epoch, launch);
            let host = self.groups[g].host;
            host.start_first(self, g, epoch)?;
        }
        Ok(())
    }
}
