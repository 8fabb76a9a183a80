//! What the three transports share: the payload the peer computes, pinning, statistics, and
//! starting a peer process.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use fleet_protocol::wire::{RobotCommand, RobotState};

pub type Res<T> = Result<T, String>;

/// Set in a re-executed bench process: which peer to run (`iceoryx2` or `unix`).
pub const PEER_ENV: &str = "FLEET_BENCH_PEER";
/// The fleet size the peer answers for.
pub const N_ENV: &str = "FLEET_BENCH_N";
/// The cpu the peer pins itself to (absent: not pinned).
pub const CPU_ENV: &str = "FLEET_BENCH_CPU";
/// How long the bench waits for one answer before it gives up.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(2);
/// How long a peer may take to start and connect.
pub const START_TIMEOUT: Duration = Duration::from_secs(20);

/// One transport, its peer started and connected.
pub trait Transport {
    /// Sends `states` for `tick` and waits for the commands answering it; returns the time from
    /// starting to write the states to holding the commands. Checks the answer afterwards.
    fn round_trip(&mut self, tick: u64, states: &[RobotState]) -> Res<Duration>;
}

/// The sim's side of a tick, outside the measurement: the states it just computed.
pub fn fill_states(states: &mut [RobotState], tick: u64) {
    for (i, s) in states.iter_mut().enumerate() {
        s.x = i as f64 + tick as f64 * 1e-3;
        s.y = -(i as f64);
        s.theta = (tick % 628) as f64 * 0.01;
    }
}

/// The peer's "controller": trivial, so that the transport is what is measured.
#[inline]
pub fn command_for(s: &RobotState) -> RobotCommand {
    RobotCommand::parking(0.1 * s.x, -0.1 * s.theta, false)
}

/// Checks (outside the measurement) that `commands` answer the states of `tick`.
pub fn check_commands(tick: u64, n: usize, commands: &[RobotCommand]) -> Res<()> {
    if commands.len() != n {
        return Err(format!(
            "tick {tick}: {} commands for {n} robots",
            commands.len()
        ));
    }
    for i in [0, n / 2, n.saturating_sub(1)] {
        if n == 0 {
            break;
        }
        let expected = 0.1 * (i as f64 + tick as f64 * 1e-3);
        if commands[i].v != expected {
            return Err(format!(
                "tick {tick}: robot {i} got v = {} instead of {expected}",
                commands[i].v
            ));
        }
    }
    Ok(())
}

/// Where the bench and its peer run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pin {
    /// Both on cpu 0.
    Same,
    /// Bench on cpu 0, peer on cpu 1.
    Split,
    /// Wherever the scheduler puts them.
    None,
}

impl Pin {
    pub fn from_env() -> Res<Self> {
        match std::env::var("FLEET_BENCH_PIN").as_deref() {
            Err(_) | Ok("same") => Ok(Pin::Same),
            Ok("split") => Ok(Pin::Split),
            Ok("none") => Ok(Pin::None),
            Ok(other) => Err(format!(
                "FLEET_BENCH_PIN={other}: expected same, split or none"
            )),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Pin::Same => "same",
            Pin::Split => "split",
            Pin::None => "none",
        }
    }
    pub fn bench_cpu(self) -> Option<usize> {
        match self {
            Pin::Same | Pin::Split => Some(0),
            Pin::None => None,
        }
    }
    pub fn peer_cpu(self) -> Option<usize> {
        match self {
            Pin::Same => Some(0),
            Pin::Split => Some(1),
            Pin::None => None,
        }
    }
}

/// Pins the calling thread (and what it spawns or executes later) to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Res<()> {
    // SAFETY: cpu_set_t is a plain bit set; the calls only read and write the one we own.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(format!(
            "cannot pin to cpu {cpu}: {}",
            std::io::Error::last_os_error()
        ))
    }
}

/// In a peer process: the fleet size and the pinning its parent asked for.
pub fn peer_setup() -> Res<usize> {
    fleet_protocol::shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    if let Ok(cpu) = std::env::var(CPU_ENV) {
        pin_to_cpu(cpu.parse().map_err(|_| format!("{CPU_ENV}={cpu}"))?)?;
    }
    let n = std::env::var(N_ENV).map_err(|_| format!("{N_ENV} is not set"))?;
    n.parse().map_err(|_| format!("{N_ENV}={n}"))
}

/// Re-executes this bench binary as the `kind` peer for `n` robots, with `extra` env vars.
/// The peer gets its own process group (a Ctrl-C reaches only the bench, which stops the peer
/// in order) and SIGTERM should the bench die.
pub fn spawn_peer(kind: &str, n: usize, pin: Pin, extra: &[(&str, &str)]) -> Res<Child> {
    use std::os::unix::process::CommandExt;
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let mut cmd = Command::new(exe);
    cmd.env(PEER_ENV, kind).env(N_ENV, n.to_string());
    match pin.peer_cpu() {
        Some(cpu) => cmd.env(CPU_ENV, cpu.to_string()),
        None => cmd.env_remove(CPU_ENV),
    };
    for (k, v) in extra {
        cmd.env(k, v);
    }
    cmd.process_group(0);
    // SAFETY: prctl(PR_SET_PDEATHSIG) is async-signal-safe and touches no memory.
    unsafe {
        cmd.pre_exec(fleet_protocol::shutdown::die_with_parent);
    }
    cmd.spawn()
        .map_err(|e| format!("cannot start the {kind} peer: {e}"))
}

/// Waits for a peer that was asked to stop; kills it if it does not within a second. Returns
/// whether it had to be killed.
pub fn reap(child: &mut Child) -> bool {
    let deadline = Instant::now() + Duration::from_secs(1);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    let _ = child.wait();
    true
}

/// Files in /dev/shm that belong to `domain`.
pub fn shm_files_of(domain: &str) -> Vec<String> {
    let prefix = fleet_protocol::domain::domain_prefix(domain);
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|f| f.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Order statistics of one transport at one size.
#[derive(Debug, Default, Clone)]
pub struct Stats {
    pub count: usize,
    pub p50: u64,
    pub p99: u64,
    pub min: u64,
    /// Smallest and largest batch median: how much the host drifted during the run.
    pub round_p50_min: u64,
    pub round_p50_max: u64,
}

impl Stats {
    pub fn of(mut ns: Vec<u64>) -> Self {
        if ns.is_empty() {
            return Self::default();
        }
        ns.sort_unstable();
        let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize];
        Self {
            count: ns.len(),
            p50: at(0.5),
            p99: at(0.99),
            min: ns[0],
            round_p50_min: 0,
            round_p50_max: 0,
        }
    }
}

/// A message buffer of a `H` header followed by `T` items, as 8-byte words so that both views
/// are aligned. For the byte transport only.
pub struct Message<H, T> {
    words: Vec<u64>,
    n: usize,
    _types: std::marker::PhantomData<(H, T)>,
}

impl<H: Copy, T: Copy> Message<H, T> {
    /// Only for the wire types: `#[repr(C)]`, alignment 8, sizes multiples of 8, every field a
    /// plain number (any bit pattern is a valid value).
    pub fn new(n: usize) -> Self {
        assert!(std::mem::align_of::<H>() <= 8 && std::mem::align_of::<T>() <= 8);
        assert_eq!(std::mem::size_of::<H>() % 8, 0);
        assert_eq!(std::mem::size_of::<T>() % 8, 0);
        let bytes = std::mem::size_of::<H>() + n * std::mem::size_of::<T>();
        Self {
            words: vec![0; bytes / 8],
            n,
            _types: std::marker::PhantomData,
        }
    }
    pub fn bytes(&self) -> &[u8] {
        // SAFETY: the words are initialised; u8 has no alignment or validity requirement.
        unsafe { std::slice::from_raw_parts(self.words.as_ptr().cast(), self.words.len() * 8) }
    }
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: as above; every byte pattern written is a valid H / T (see `new`).
        unsafe {
            std::slice::from_raw_parts_mut(self.words.as_mut_ptr().cast(), self.words.len() * 8)
        }
    }
    pub fn header(&self) -> &H {
        // SAFETY: the buffer starts with size_of::<H>() bytes, 8-aligned; H is plain numbers.
        unsafe { &*self.words.as_ptr().cast::<H>() }
    }
    pub fn header_mut(&mut self) -> &mut H {
        // SAFETY: as in `header`.
        unsafe { &mut *self.words.as_mut_ptr().cast::<H>() }
    }
    pub fn items(&self) -> &[T] {
        // SAFETY: n items of T follow the header, 8-aligned (size_of::<H>() % 8 == 0).
        unsafe {
            let p = self
                .words
                .as_ptr()
                .cast::<u8>()
                .add(std::mem::size_of::<H>());
            std::slice::from_raw_parts(p.cast::<T>(), self.n)
        }
    }
    pub fn items_mut(&mut self) -> &mut [T] {
        // SAFETY: as in `items`.
        unsafe {
            let p = self
                .words
                .as_mut_ptr()
                .cast::<u8>()
                .add(std::mem::size_of::<H>());
            std::slice::from_raw_parts_mut(p.cast::<T>(), self.n)
        }
    }
}
