//! The recorder's thread: turns frames into Foxglove messages on the recording's channels,
//! and flushes the MCAP file's chunk every FLUSH_INTERVAL, so a process killed outright
//! leaves all but the last moments readable.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam::channel::{Receiver, RecvTimeoutError, Sender};
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::{RobotState, RobotStatus};
use foxglove::messages::{log::Level, Log};
use foxglove::{McapWriterHandle, WebSocketServerHandle};
use tracing::warn;

use super::channels::Channels;
use super::frame::{seconds_to_ns, Frame};
use super::messages::{FleetCommands, FleetStatus, RobotCommandView, RobotStatusView};
use super::scene::{self, stamp};

const FLUSH_INTERVAL: Duration = Duration::from_secs(1);
/// Live clients get the simulated clock at most this often (wall clock): every tick of a fast
/// lockstep run would fill the server's control queue, and the SDK drops a client then.
const TIME_BROADCAST_INTERVAL: Duration = Duration::from_millis(33);
/// How long the live server gets to say goodbye to its clients at the end; a client that has
/// stopped reading would otherwise hold the sim forever.
const SERVER_STOP_GRACE: Duration = Duration::from_secs(1);
/// Test hook: the recorder sleeps this many milliseconds per tick, to make it fall behind.
pub const DELAY_ENV: &str = "FLEET_TEST_RECORDER_DELAY_MS";

/// What the sim sends the recorder.
pub enum Item {
    /// A tick, after `dropped_before` ticks that were due but not recorded (the recorder was
    /// behind).
    Frame { frame: Frame, dropped_before: u64 },
    /// A line for `/log` at simulated time `t`.
    Note {
        level: Level,
        message: String,
        t: f64,
    },
}

pub struct Writer {
    pub scenario: ResolvedScenario,
    pub channels: Arc<Channels>,
    pub mcap: Option<McapWriterHandle<BufWriter<File>>>,
    pub live: Option<WebSocketServerHandle>,
    pub items: Receiver<Item>,
    pub recycle: Sender<Frame>,
}

impl Writer {
    /// Runs until the sim drops its sender, then closes the file: returns the ticks written.
    pub fn run(mut self) -> anyhow::Result<u64> {
        let mut written = 0u64;
        let mut last_flush = Instant::now();
        let mut last_time_sent: Option<Instant> = None;
        let delay = std::env::var(DELAY_ENV)
            .ok()
            .and_then(|v| v.parse().ok())
            .map(Duration::from_millis);
        loop {
            match self.items.recv_timeout(FLUSH_INTERVAL) {
                Ok(Item::Frame {
                    frame,
                    dropped_before,
                }) => {
                    if dropped_before > 0 {
                        self.note(
                            Level::Warning,
                            &format!(
                                "recorder fell behind: {dropped_before} ticks not recorded \
                                 before t = {:.2} s",
                                frame.t
                            ),
                            frame.t,
                        );
                    }
                    if let Some(d) = delay {
                        std::thread::sleep(d);
                    }
                    self.write(&frame);
                    written += 1;
                    if let Some(server) = &self.live {
                        if last_time_sent.is_none_or(|t| t.elapsed() >= TIME_BROADCAST_INTERVAL) {
                            last_time_sent = Some(Instant::now());
                            server.broadcast_time(frame.time_ns());
                        }
                    }
                    let _ = self.recycle.try_send(frame);
                }
                Ok(Item::Note { level, message, t }) => self.note(level, &message, t),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if last_flush.elapsed() >= FLUSH_INTERVAL {
                last_flush = Instant::now();
                if let Some(mcap) = &self.mcap {
                    if let Err(e) = mcap.flush() {
                        warn!("cannot flush the MCAP recording: {e}");
                    }
                }
            }
        }
        // The file first: nothing the live clients do may keep it from being closed.
        let closed = match self.mcap.take() {
            Some(mcap) => mcap
                .close()
                .map_err(anyhow::Error::from)
                .and_then(|mut file| Ok(file.flush()?))
                .map_err(|e| anyhow::anyhow!("cannot finish the MCAP recording: {e}")),
            None => Ok(()),
        };
        if let Some(server) = self.live.take() {
            stop_within(server, SERVER_STOP_GRACE);
        }
        closed.map(|()| written)
    }

    fn note(&self, level: Level, message: &str, t: f64) {
        let ns = seconds_to_ns(t);
        self.channels.log.log_with_time(
            &Log {
                timestamp: Some(stamp(ns)),
                level: level as i32,
                message: message.to_owned(),
                name: "fleet-sim".into(),
                ..Default::default()
            },
            ns,
        );
    }

    fn write(&self, f: &Frame) {
        let (c, s, ns) = (&self.channels, &self.scenario, f.time_ns());
        if c.robots.has_sinks() {
            c.robots.log_with_time(&scene::robots(s, f), ns);
        }
        if c.poses.has_sinks() {
            c.poses.log_with_time(&scene::poses(f), ns);
        }
        if c.commands.has_sinks() {
            c.commands.log_with_time(&commands(f), ns);
        }
        if c.status.has_sinks() {
            c.status.log_with_time(&status(s, f), ns);
        }
    }
}

/// Stops the live server, waiting at most `grace` for its clients to be told; after that its
/// tasks are left to end with the process.
fn stop_within(server: WebSocketServerHandle, grace: Duration) {
    let shutdown = server.stop();
    let (done, stopped) = crossbeam::channel::bounded(1);
    let waiter = std::thread::Builder::new()
        .name("live-stop".into())
        .spawn(move || {
            shutdown.wait_blocking();
            let _ = done.send(());
        });
    if waiter.is_ok() && stopped.recv_timeout(grace).is_err() {
        warn!("a live client did not take the server's goodbye within {grace:?}; leaving it");
    }
}

fn commands(f: &Frame) -> FleetCommands {
    FleetCommands {
        tick: f.tick,
        sim_time: f.t,
        commands: f
            .applied
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let [ref_x, ref_y] = a.reference.unwrap_or([0.0, 0.0]);
                RobotCommandView {
                    robot: i as u32,
                    v: a.v,
                    omega: a.omega,
                    has_reference: a.reference.is_some(),
                    ref_x,
                    ref_y,
                }
            })
            .collect(),
    }
}

/// The referee's tracking error of a robot at its state's tick, from the reference the state
/// carries: the distance to the path's nearest point for a path, else to the reference.
fn referee_error(r: &RobotState) -> Option<f64> {
    let to = |x: f64, y: f64| (r.x - x).hypot(r.y - y);
    match r.path_point() {
        Some((_, p)) => Some(to(p[0], p[1])),
        None => r.reference().map(|q| to(q.x, q.y)),
    }
}

fn status(s: &ResolvedScenario, f: &Frame) -> FleetStatus {
    let robots: Vec<RobotStatusView> = f
        .states
        .iter()
        .zip(&s.robots)
        .enumerate()
        .map(|(i, (r, spec))| {
            let goal = spec.task.final_goal();
            let reported = f.reported[i];
            RobotStatusView {
                robot: i as u32,
                task: spec.task.kind().into(),
                done: f.done[i],
                phase: if reported.tracking {
                    "tracking"
                } else {
                    "parking"
                }
                .into(),
                body: RobotStatus::from_wire(r.status)
                    .map_or("unknown", RobotStatus::as_str)
                    .into(),
                distance_to_goal: (r.x - goal.x).hypot(r.y - goal.y),
                tracking_error: referee_error(r).unwrap_or(0.0),
                v: r.v,
                omega: r.omega,
                collisions: f.collisions.get(i).copied().unwrap_or(0),
                min_clearance: f.min_clearance.get(i).copied().flatten(),
                claimed_tracking_error: reported.tracking_error.unwrap_or(0.0),
            }
        })
        .collect();
    FleetStatus {
        tick: f.tick,
        sim_time: f.t,
        robots_done: f.done.iter().filter(|d| **d).count() as u32,
        robots,
        collisions: f.total_collisions,
    }
}
