//! The live view: a Foxglove WebSocket server on the recording's context. A client that
//! subscribes to a topic sent once at the start (the arena, the goals) gets it right away.

use std::net::SocketAddr;
use std::sync::Arc;

use anyhow::{Context as _, Result};
use foxglove::messages::{PosesInFrame, SceneUpdate};
use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, WebSocketServerHandle};

use super::channels::Channels;

/// The messages logged once, at time 0.
pub struct Statics {
    pub arena: SceneUpdate,
    pub goals: SceneUpdate,
    pub goal_poses: PosesInFrame,
}

struct SendStaticsOnSubscribe {
    channels: Arc<Channels>,
    statics: Arc<Statics>,
}

impl ServerListener for SendStaticsOnSubscribe {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let (c, s, sink) = (&self.channels, &self.statics, client.sink_id());
        let at_start = || PartialMetadata::with_log_time(0u64);
        if channel.id() == c.arena.id() {
            c.arena.log_with_meta_to_sink(&s.arena, at_start(), sink);
        } else if channel.id() == c.goals.id() {
            c.goals.log_with_meta_to_sink(&s.goals, at_start(), sink);
        } else if channel.id() == c.goal_poses.id() {
            c.goal_poses
                .log_with_meta_to_sink(&s.goal_poses, at_start(), sink);
        }
    }
}

pub fn serve(
    ctx: &Arc<Context>,
    addr: SocketAddr,
    channels: Arc<Channels>,
    statics: Arc<Statics>,
) -> Result<WebSocketServerHandle> {
    ctx.websocket_server()
        .name("fleet")
        .bind(addr.ip().to_string(), addr.port())
        .capabilities([Capability::Time])
        .listener(Arc::new(SendStaticsOnSubscribe { channels, statics }))
        .start_blocking()
        .with_context(|| format!("cannot serve the live view on {addr}"))
}
