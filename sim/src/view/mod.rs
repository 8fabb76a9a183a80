//! What the outside sees of a run while it goes: an MCAP recording for Foxglove (`--mcap`) and
//! a live Foxglove WebSocket view (`--live`), both fed from one Foxglove context by a thread
//! of their own. The sim hands that thread a copy of each recorded tick over a bounded
//! channel and never waits for it: when the channel is full, the tick is dropped, counted, and
//! noted in the recording.

mod channels;
mod frame;
mod live;
mod messages;
mod scene;
mod writer;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::thread::JoinHandle;

use anyhow::{Context as _, Result};
use crossbeam::channel::{bounded, Receiver, Sender, TrySendError};
use fleet_protocol::results::Recording;
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::shutdown;
use fleet_protocol::wire::RobotState;
use foxglove::messages::log::Level;
use foxglove::{Context, McapCompression, McapWriteOptions};

pub use channels::{ARENA, COMMANDS, GOALS, GOAL_POSES, LOG, POSES, ROBOTS, STATUS};
pub use frame::Frame;

use crate::record::{Applied, TaskTracker};
use crate::world::Contacts;
use channels::Channels;
use live::Statics;
use writer::{Item, Writer};

/// Ticks in flight to the recorder are bounded by this much memory.
const QUEUE_BYTES: usize = 64 << 20;
const CHUNK_BYTES: u64 = 1 << 20;

#[derive(Debug, Clone, Default)]
pub struct ViewConfig {
    /// Write an MCAP file here (refused if it exists).
    pub mcap: Option<PathBuf>,
    /// Record every K-th control tick (≥ 1).
    pub every: u64,
    /// Serve the live view here.
    pub live: Option<SocketAddr>,
}

impl ViewConfig {
    pub fn is_on(&self) -> bool {
        self.mcap.is_some() || self.live.is_some()
    }
}

/// What a recorded tick shows: the states published, the commands applied and what the
/// controller and the referee said of each robot.
#[derive(Clone, Copy)]
pub struct Seen<'a> {
    pub states: &'a [RobotState],
    pub applied: &'a [Applied],
    pub tracker: &'a TaskTracker,
    /// Collisions and clearances so far.
    pub contacts: &'a Contacts,
}

pub struct View {
    channels: Arc<Channels>,
    items: Option<Sender<Item>>,
    recycled: Receiver<Frame>,
    thread: Option<JoinHandle<Result<u64>>>,
    cfg: ViewConfig,
    /// Ticks due for recording that the recorder could not take, in all and since the last
    /// one it took.
    dropped: u64,
    dropped_since: u64,
    /// The recorder thread has ended early (its error comes out of `finish`).
    recorder_gone: bool,
}

impl View {
    /// Opens the file and starts the server; `None` when neither is asked for.
    pub fn start(cfg: &ViewConfig, s: &ResolvedScenario) -> Result<Option<View>> {
        if !cfg.is_on() {
            return Ok(None);
        }
        anyhow::ensure!(cfg.every >= 1, "--mcap-every must be at least 1");
        let ctx = Context::new();
        let channels = Arc::new(Channels::new(&ctx));
        let statics = Arc::new(Statics {
            arena: scene::arena(s),
            goals: scene::goals(s),
            goal_poses: scene::goal_poses(s),
        });
        // The server first: if its address is taken, no file has been made.
        let live = match cfg.live {
            Some(addr) => Some(shutdown::with_stop_signals_blocked(|| {
                live::serve(&ctx, addr, channels.clone(), statics.clone())
            })?),
            None => None,
        };
        let mcap = match &cfg.mcap {
            Some(path) => {
                // New (O_EXCL), never through a link at the name.
                let file = fleet_protocol::results_file::create_new_result_file(path)
                    .with_context(|| format!("cannot create the recording {}", path.display()))?;
                Some(
                    ctx.mcap_writer_with_options(
                        McapWriteOptions::default()
                            .chunk_size(Some(CHUNK_BYTES))
                            .compression(Some(McapCompression::Lz4)),
                    )
                    .create(std::io::BufWriter::new(file))
                    .with_context(|| format!("cannot create the recording {}", path.display()))?,
                )
            }
            None => None,
        };
        // The file gets the one-off topics now; a live client gets them when it subscribes.
        channels.arena.log_with_time(&statics.arena, 0u64);
        channels.goals.log_with_time(&statics.goals, 0u64);
        channels.goal_poses.log_with_time(&statics.goal_poses, 0u64);
        let frame_bytes = s.robots.len().max(1) * (size_of::<RobotState>() + 64);
        let capacity = (QUEUE_BYTES / frame_bytes).clamp(2, 256);
        let (items, items_rx) = bounded(capacity);
        // Room for every frame in flight: a recorder that catches up returns them all.
        let (recycle, recycled) = bounded(capacity + 1);
        let writer = Writer {
            scenario: s.clone(),
            channels: channels.clone(),
            mcap,
            live,
            items: items_rx,
            recycle,
        };
        let thread = shutdown::with_stop_signals_blocked(|| {
            std::thread::Builder::new()
                .name("recorder".into())
                .spawn(move || {
                    let _ctx = ctx; // the sinks live as long as the context
                    writer.run()
                })
        })
        .context("cannot start the recorder thread")?;
        Ok(Some(View {
            channels,
            items: Some(items),
            recycled,
            thread: Some(thread),
            cfg: cfg.clone(),
            dropped: 0,
            dropped_since: 0,
            recorder_gone: false,
        }))
    }

    /// Hands tick `tick` to the recorder if it is one to record (every K-th, and the run's
    /// last, `last`) and someone takes it.
    pub fn offer(&mut self, tick: u64, t: f64, seen: Seen<'_>, last: bool) {
        let Seen {
            states,
            applied,
            tracker,
            contacts,
        } = seen;
        let due = last || tick.is_multiple_of(self.cfg.every);
        if !due || self.recorder_gone || !self.channels.per_tick_wanted() {
            return;
        }
        let Some(items) = &self.items else { return };
        if items.is_full() {
            self.drop_tick();
            return;
        }
        let mut frame = self.recycled.try_recv().unwrap_or_default();
        frame.tick = tick;
        frame.t = t;
        refill(&mut frame.states, states.iter().copied());
        refill(&mut frame.applied, applied.iter().copied());
        let n = states.len();
        refill(&mut frame.reported, (0..n).map(|i| tracker.reported(i)));
        refill(
            &mut frame.done,
            (0..n).map(|i| tracker.done_at(i).is_some()),
        );
        frame.take_contacts(contacts, n);
        let item = Item::Frame {
            frame,
            dropped_before: self.dropped_since,
        };
        match items.try_send(item) {
            Ok(()) => self.dropped_since = 0,
            Err(TrySendError::Full(_)) => self.drop_tick(),
            Err(TrySendError::Disconnected(_)) => {
                tracing::warn!("the recorder has stopped: recording no more ticks");
                self.recorder_gone = true;
            }
        }
    }

    fn drop_tick(&mut self) {
        if self.dropped == 0 {
            tracing::warn!("the recorder fell behind the sim: recording fewer ticks");
        }
        self.dropped += 1;
        self.dropped_since += 1;
    }

    /// A line in the recording's `/log` (dropped, like a tick, if the recorder is behind).
    pub fn note(&self, message: String, t: f64) {
        if let Some(items) = &self.items {
            let _ = items.try_send(Item::Note {
                level: Level::Info,
                message,
                t,
            });
        }
    }

    /// Lets the recorder write what it has, closes the file and stops the server. A recorder
    /// that failed is reported in the result, not as an error: the run's results stand.
    pub fn finish(mut self, t: f64) -> Recording {
        if self.dropped_since > 0 {
            if let Some(items) = &self.items {
                // The end is worth waiting for: the drops since the last recorded tick.
                let _ = items.send(Item::Note {
                    level: Level::Warning,
                    message: format!(
                        "recorder fell behind: the last {} ticks due were not recorded",
                        self.dropped_since
                    ),
                    t,
                });
            }
        }
        let (written, error) = match self.stop() {
            Ok(n) => (n, None),
            Err(e) => {
                tracing::warn!("{e:#}");
                (0, Some(format!("{e:#}")))
            }
        };
        Recording {
            mcap: self.cfg.mcap.as_ref().map(|p| p.display().to_string()),
            live: self.cfg.live.map(|a| a.to_string()),
            every: self.cfg.every,
            ticks_recorded: written,
            ticks_dropped: self.dropped,
            error,
        }
    }

    fn stop(&mut self) -> Result<u64> {
        drop(self.items.take());
        match self.thread.take() {
            Some(thread) => thread
                .join()
                .map_err(|_| anyhow::anyhow!("the recorder thread panicked"))?,
            None => Ok(0),
        }
    }
}

impl Drop for View {
    /// An early return of the run still closes the file properly.
    fn drop(&mut self) {
        if let Err(e) = self.stop() {
            tracing::warn!("{e:#}");
        }
    }
}

fn refill<T>(v: &mut Vec<T>, items: impl Iterator<Item = T>) {
    v.clear();
    v.extend(items);
}
