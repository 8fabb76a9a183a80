//! The recording's topics, built once on one Foxglove context: the MCAP file and the live
//! server's clients are both sinks of it.

use std::sync::Arc;

use foxglove::messages::{Log, PosesInFrame, SceneUpdate};
use foxglove::{Channel, Context};

use super::messages::{FleetCommands, FleetStatus};

pub const ARENA: &str = "/arena";
pub const GOALS: &str = "/goals";
pub const GOAL_POSES: &str = "/robots/goals";
pub const ROBOTS: &str = "/robots";
pub const POSES: &str = "/robots/poses";
pub const COMMANDS: &str = "/robots/commands";
pub const STATUS: &str = "/robots/status";
pub const LOG: &str = "/log";

pub struct Channels {
    pub arena: Channel<SceneUpdate>,
    pub goals: Channel<SceneUpdate>,
    pub goal_poses: Channel<PosesInFrame>,
    pub robots: Channel<SceneUpdate>,
    pub poses: Channel<PosesInFrame>,
    pub commands: Channel<FleetCommands>,
    pub status: Channel<FleetStatus>,
    pub log: Channel<Log>,
}

impl Channels {
    pub fn new(ctx: &Arc<Context>) -> Self {
        Self {
            arena: ctx.channel_builder(ARENA).build(),
            goals: ctx.channel_builder(GOALS).build(),
            goal_poses: ctx.channel_builder(GOAL_POSES).build(),
            robots: ctx.channel_builder(ROBOTS).build(),
            poses: ctx.channel_builder(POSES).build(),
            commands: ctx.channel_builder(COMMANDS).build(),
            status: ctx.channel_builder(STATUS).build(),
            log: ctx.channel_builder(LOG).build(),
        }
    }

    /// Whether anyone takes the per-tick topics: the MCAP file, or a live client subscribed
    /// to one of them. Nobody: the sim does not even copy the tick.
    pub fn per_tick_wanted(&self) -> bool {
        self.robots.has_sinks()
            || self.poses.has_sinks()
            || self.commands.has_sinks()
            || self.status.has_sinks()
    }
}
