//! The same exchange over a Unix domain socket between two processes: the bench writes a
//! `StateHeader` and N `RobotState`s as bytes in one `write_all`, the peer reads them with one
//! `read_exact` and answers a `CommandHeader` and N `RobotCommand`s the same way. Both block in
//! the kernel; the socket's default buffer sizes are kept (what a user gets).

use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::process::Child;
use std::time::{Duration, Instant};

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::wire::{CommandHeader, RobotCommand, RobotState, StateHeader, SCHEMA_VERSION};

use crate::common::{self, Message, Pin, Res, Transport, START_TIMEOUT};

const SOCKET_ENV: &str = "FLEET_BENCH_SOCKET";

pub struct Link {
    stream: Option<UnixStream>,
    peer: Child,
    out: Message<StateHeader, RobotState>,
    back: Message<CommandHeader, RobotCommand>,
    n: usize,
}

impl Link {
    pub fn start(n: usize, pin: Pin) -> Res<Self> {
        let path: PathBuf =
            std::env::temp_dir().join(format!("fleet-bench-{}-n{n}.sock", std::process::id()));
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path).map_err(|e| format!("bind {path:?}: {e}"))?;
        let mut peer = common::spawn_peer("unix", n, pin, &[(SOCKET_ENV, path.to_str().unwrap())])?;
        // Accept without hanging forever on a peer that failed to start.
        listener.set_nonblocking(true).map_err(|e| e.to_string())?;
        let deadline = Instant::now() + START_TIMEOUT;
        let accepted = loop {
            match listener.accept() {
                Ok((stream, _)) => break Ok(stream),
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) => break Err(format!("accept: {e}")),
            }
            if let Ok(Some(status)) = peer.try_wait() {
                break Err(format!("the unix peer exited at start: {status}"));
            }
            if Instant::now() > deadline {
                break Err("the unix peer did not connect".into());
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let _ = std::fs::remove_file(&path);
        let stream = match accepted {
            Ok(s) => s,
            Err(e) => {
                let _ = peer.kill();
                let _ = peer.wait();
                return Err(e);
            }
        };
        stream.set_nonblocking(false).map_err(|e| e.to_string())?;
        Ok(Link {
            stream: Some(stream),
            peer,
            out: Message::new(n),
            back: Message::new(n),
            n,
        })
    }
}

impl Transport for Link {
    fn round_trip(&mut self, tick: u64, states: &[RobotState]) -> Res<Duration> {
        let stream = self.stream.as_mut().unwrap();
        let t0 = Instant::now();
        *self.out.header_mut() =
            StateHeader::new(0, tick, tick as f64 * 0.01, states.len() as u32, &[1]);
        self.out.items_mut().copy_from_slice(states);
        stream
            .write_all(self.out.bytes())
            .map_err(|e| format!("unix: write: {e}"))?;
        stream
            .read_exact(self.back.bytes_mut())
            .map_err(|e| format!("unix: read: {e}"))?;
        let t1 = Instant::now();
        if self.back.header().tick != tick {
            return Err(format!(
                "unix: answer for tick {} to tick {tick}",
                self.back.header().tick
            ));
        }
        common::check_commands(tick, self.n, self.back.items())?;
        Ok(t1 - t0)
    }
}

impl Drop for Link {
    /// Closing the socket ends the peer (it reads end-of-file).
    fn drop(&mut self) {
        drop(self.stream.take());
        common::reap(&mut self.peer);
    }
}

/// The peer process: read one tick's states, answer its commands, until end-of-file.
pub fn run_peer() -> Res<()> {
    let n = common::peer_setup()?;
    let path = std::env::var(SOCKET_ENV).map_err(|_| format!("{SOCKET_ENV} is not set"))?;
    let mut stream = UnixStream::connect(&path).map_err(|e| format!("connect {path}: {e}"))?;
    let mut input: Message<StateHeader, RobotState> = Message::new(n);
    let mut output: Message<CommandHeader, RobotCommand> = Message::new(n);
    loop {
        match stream.read_exact(input.bytes_mut()) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(format!("read: {e}")),
        }
        let header = *input.header();
        if header.robot_count as usize != n {
            return Err(format!("{} robots in a peer for {n}", header.robot_count));
        }
        for (c, s) in output.items_mut().iter_mut().zip(input.items()) {
            *c = common::command_for(s);
        }
        *output.header_mut() = CommandHeader {
            schema_version: SCHEMA_VERSION,
            layout_fingerprint: fleet_protocol::wire::LAYOUT_FINGERPRINT,
            epoch: header.active_epoch(0),
            tick: header.tick,
            robot_count: n as u32,
            compute_ns: 0,
            sent_at_ns: monotonic_ns(),
        };
        stream
            .write_all(output.bytes())
            .map_err(|e| format!("write: {e}"))?;
    }
}
