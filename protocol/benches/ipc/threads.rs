//! No IPC at all, the floor: a peer thread of the bench process, the buffers handed over on
//! crossbeam channels and handed back for reuse (no allocation per tick). `recv` blocks
//! (crossbeam spins and yields briefly before it parks the thread).

use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::{bounded, Receiver, Sender};
use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::wire::{CommandHeader, RobotCommand, RobotState, StateHeader, SCHEMA_VERSION};

use crate::common::{self, Pin, Res, Transport};

/// Bench → peer: the states, and the command buffer the peer answered in last time.
struct StateMsg {
    header: StateHeader,
    states: Vec<RobotState>,
    spare: Vec<RobotCommand>,
}

/// Peer → bench: the commands, and the state buffer back.
struct CommandMsg {
    header: CommandHeader,
    commands: Vec<RobotCommand>,
    spare: Vec<RobotState>,
}

pub struct Link {
    to_peer: Option<Sender<StateMsg>>,
    from_peer: Receiver<CommandMsg>,
    peer: Option<JoinHandle<()>>,
    state_buf: Vec<RobotState>,
    command_buf: Vec<RobotCommand>,
    n: usize,
}

impl Link {
    pub fn start(n: usize, pin: Pin) -> Res<Self> {
        let (to_peer, peer_in) = bounded::<StateMsg>(1);
        let (peer_out, from_peer) = bounded::<CommandMsg>(1);
        let cpu = pin.peer_cpu();
        let peer = std::thread::Builder::new()
            .name("bench-peer".into())
            .spawn(move || {
                if let Some(cpu) = cpu {
                    common::pin_to_cpu(cpu).expect("pinning the peer thread");
                }
                // Ends when the bench drops its sender.
                while let Ok(msg) = peer_in.recv() {
                    let mut commands = msg.spare;
                    for (c, s) in commands.iter_mut().zip(&msg.states) {
                        *c = common::command_for(s);
                    }
                    let header = CommandHeader {
                        schema_version: SCHEMA_VERSION,
                        layout_fingerprint: fleet_protocol::wire::LAYOUT_FINGERPRINT,
                        epoch: msg.header.active_epoch(0),
                        tick: msg.header.tick,
                        robot_count: msg.states.len() as u32,
                        compute_ns: 0,
                        sent_at_ns: monotonic_ns(),
                    };
                    let back = CommandMsg {
                        header,
                        commands,
                        spare: msg.states,
                    };
                    if peer_out.send(back).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| format!("cannot start the peer thread: {e}"))?;
        Ok(Link {
            to_peer: Some(to_peer),
            from_peer,
            peer: Some(peer),
            state_buf: vec![RobotState::default(); n],
            command_buf: vec![RobotCommand::default(); n],
            n,
        })
    }
}

impl Transport for Link {
    fn round_trip(&mut self, tick: u64, states: &[RobotState]) -> Res<Duration> {
        let t0 = Instant::now();
        let mut buf = std::mem::take(&mut self.state_buf);
        buf.copy_from_slice(states);
        let msg = StateMsg {
            header: StateHeader::new(0, tick, tick as f64 * 0.01, states.len() as u32, &[1]),
            states: buf,
            spare: std::mem::take(&mut self.command_buf),
        };
        self.to_peer
            .as_ref()
            .unwrap()
            .send(msg)
            .map_err(|_| "threads: the peer thread is gone".to_string())?;
        let back = self
            .from_peer
            .recv()
            .map_err(|_| "threads: the peer thread is gone".to_string())?;
        let t1 = Instant::now();
        if back.header.tick != tick {
            return Err(format!(
                "threads: answer for tick {} to {tick}",
                back.header.tick
            ));
        }
        common::check_commands(tick, self.n, &back.commands)?;
        self.command_buf = back.commands;
        self.state_buf = back.spare;
        Ok(t1 - t0)
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        drop(self.to_peer.take());
        if let Some(peer) = self.peer.take() {
            let _ = peer.join();
        }
    }
}
