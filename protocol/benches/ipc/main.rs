//! The state → commands round trip of one control tick, per fleet size, over three transports
//! measured side by side in one run:
//!
//! * `iceoryx2`: the project's real services and payloads (`fleet_protocol::services`), between
//!   two processes, exactly as the sim and the controller exchange them: the bench ("sim") bulk
//!   copies N `RobotState`s into a loan (`write_from_slice`), sends, notifies `state_ready`; the
//!   peer ("controller") reads them in place, answers into a loaned `RobotCommand` slice, sends,
//!   notifies `commands_ready`. Both block on `Listener::timed_wait`; nobody spins.
//! * `unix-socket`: the same exchange over a `UnixStream` between two processes (header + N
//!   states as bytes, answered by header + N commands as bytes): what a user would pick instead.
//! * `threads`: two threads of one process handing the buffers over crossbeam channels: no IPC
//!   at all, the floor.
//!
//! Round trip = from the bench starting to write the N states (loan, copy, send) to the bench
//! holding the N commands (the received sample / the filled buffer). The bench re-executes
//! itself as the peer process (`FLEET_BENCH_PEER=iceoryx2|unix`). Each peer is started once per
//! (transport, N) and kept alive; the transports are interleaved in rounds (order rotating each
//! round) so host noise hits all three alike, each batch starts with discarded warm-up trips.
//!
//! From the repository's root:
//!
//! ```text
//! cargo bench -p fleet-protocol --bench ipc                        # pin=same (default)
//! FLEET_BENCH_PIN=split cargo bench -p fleet-protocol --bench ipc  # bench on cpu 0, peer on 1
//! FLEET_BENCH_PIN=none  cargo bench -p fleet-protocol --bench ipc  # the scheduler decides
//! ```
//! Other knobs: `FLEET_BENCH_ROUNDS` (default 20), `FLEET_BENCH_SIZES` (default `1,1000,10000`),
//! `FLEET_BENCH_PACE_HZ=50` (a pause of one period before each round trip, as in a 50 Hz
//! realtime run: both sides idle, every round trip pays a wake-up; 25 samples per round).
//!
//! Afterwards nothing of the bench is left in /dev/shm (domains `bench-<pid>-n<N>`): the bench
//! checks that itself and says so. The machine has 2 cores; anything else running (a build)
//! shows in the numbers, so the load average is printed before and after.

mod common;
mod iox2;
mod threads;
mod unix;

use std::time::{Duration, Instant};

use common::{pin_to_cpu, Pin, Res, Stats, Transport, PEER_ENV};
use fleet_protocol::wire::RobotState;

const TRANSPORTS: [&str; 3] = ["iceoryx2", "unix-socket", "threads"];

/// Round trips per batch (one batch per transport per round) and warm-up trips, by fleet size.
fn batch_for(n: usize) -> (usize, usize) {
    if n <= 2000 {
        (2000, 50)
    } else {
        (500, 20)
    }
}

fn main() {
    if let Ok(kind) = std::env::var(PEER_ENV) {
        // Re-executed as the peer process of one transport.
        let result = match kind.as_str() {
            "iceoryx2" => iox2::run_peer(),
            "unix" => unix::run_peer(),
            other => Err(format!("unknown peer kind '{other}'")),
        };
        if let Err(e) = result {
            eprintln!("bench peer ({kind}): {e}");
            std::process::exit(1);
        }
        return;
    }
    if let Err(e) = run_bench() {
        eprintln!("ipc bench failed: {e}");
        std::process::exit(1);
    }
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> Res<T> {
    match std::env::var(name) {
        Ok(v) => v
            .trim()
            .parse()
            .map_err(|_| format!("{name}={v}: cannot parse")),
        Err(_) => Ok(default),
    }
}

fn run_bench() -> Res<()> {
    // cargo passes `--bench`; anything else is not ours to interpret.
    let pin = Pin::from_env()?;
    let rounds: usize = env_or("FLEET_BENCH_ROUNDS", 20)?;
    let sizes: Vec<usize> = match std::env::var("FLEET_BENCH_SIZES") {
        Ok(s) => s
            .split(',')
            .map(|x| {
                x.trim()
                    .parse()
                    .map_err(|_| format!("FLEET_BENCH_SIZES: bad '{x}'"))
            })
            .collect::<Res<_>>()?,
        Err(_) => vec![1, 1000, 10000],
    };
    // Paced (the realtime case): a pause of one control period before every round trip, so
    // that both sides have gone idle and each round trip pays a wake-up, as in a 50 Hz run.
    let pace: Option<Duration> = match std::env::var("FLEET_BENCH_PACE_HZ") {
        Ok(hz) => {
            let hz: f64 = hz
                .parse()
                .map_err(|_| format!("FLEET_BENCH_PACE_HZ: bad '{hz}'"))?;
            if !(hz > 0.0 && hz.is_finite()) {
                return Err("FLEET_BENCH_PACE_HZ must be positive".into());
            }
            Some(Duration::from_secs_f64(1.0 / hz))
        }
        Err(_) => None,
    };
    // Ctrl-C ends the run through the normal cleanup path (peers live in their own process
    // group, so only the bench gets it and stops them).
    fleet_protocol::shutdown::install();
    fleet_protocol::node::quiet_iceoryx2_logs();
    if let Some(cpu) = pin.bench_cpu() {
        pin_to_cpu(cpu)?;
    }

    println!(
        "fleet ipc bench: state→commands round trip, pin={} (bench cpu {}, peer cpu {}), \
         {rounds} rounds, blocking waits, {}",
        pin.name(),
        pace.map_or("back to back".to_owned(), |p| format!(
            "paced every {:.1} ms",
            p.as_secs_f64() * 1e3
        )),
        pin.bench_cpu().map_or("any".into(), |c| c.to_string()),
        pin.peer_cpu().map_or("any".into(), |c| c.to_string()),
    );
    println!("load average before: {}", loadavg());

    let mut results: Vec<(usize, &str, Stats)> = Vec::new();
    for &n in &sizes {
        let (batch, warmup) = batch_for(n);
        // Paced, every sample costs a period: fewer of them.
        let (batch, warmup) = if pace.is_some() {
            (batch.min(25), warmup.min(2))
        } else {
            (batch, warmup)
        };
        let domain = format!("bench-{}-n{n}", std::process::id());
        let started = Instant::now();
        let mut links: Vec<Box<dyn Transport>> = vec![
            Box::new(iox2::Link::start(&domain, n, pin)?),
            Box::new(unix::Link::start(n, pin)?),
            Box::new(threads::Link::start(n, pin)?),
        ];
        let mut states = vec![RobotState::default(); n];
        let mut tick: u64 = 1;
        let mut samples: Vec<Vec<u64>> = vec![Vec::with_capacity(rounds * batch); links.len()];
        let mut round_p50: Vec<Vec<u64>> = vec![Vec::with_capacity(rounds); links.len()];
        // Initial warm-up of each link: pages of the shared memory, socket buffers, caches.
        for link in links.iter_mut() {
            for _ in 0..(4 * warmup) {
                round_trip(link.as_mut(), &mut states, &mut tick)?;
            }
        }
        for round in 0..rounds {
            for k in 0..links.len() {
                let t = (round + k) % links.len();
                let link = links[t].as_mut();
                for _ in 0..warmup {
                    round_trip(link, &mut states, &mut tick)?;
                }
                let mut batch_ns = Vec::with_capacity(batch);
                for _ in 0..batch {
                    if let Some(period) = pace {
                        std::thread::sleep(period);
                    }
                    batch_ns.push(round_trip(link, &mut states, &mut tick)?);
                }
                samples[t].extend_from_slice(&batch_ns);
                round_p50[t].push(Stats::of(batch_ns).p50);
                if fleet_protocol::shutdown::requested().is_some() {
                    return Err("interrupted".into());
                }
            }
        }
        // Stop the peers, drop the nodes, release the domain (Drop does it; explicit order).
        for link in links.drain(..) {
            drop(link);
        }
        fleet_protocol::node::release_domain_if_unused(&domain);
        let left = common::shm_files_of(&domain);
        if !left.is_empty() {
            println!("WARNING: /dev/shm still holds files of {domain}: {left:?}");
        }
        eprintln!(
            "  N = {n}: {:.1} s, {} round trips per transport",
            started.elapsed().as_secs_f64(),
            rounds * batch
        );
        for (t, name) in TRANSPORTS.iter().enumerate() {
            let mut stats = Stats::of(std::mem::take(&mut samples[t]));
            let per_round = &round_p50[t];
            stats.round_p50_min = per_round.iter().copied().min().unwrap_or(0);
            stats.round_p50_max = per_round.iter().copied().max().unwrap_or(0);
            results.push((n, name, stats));
        }
    }
    println!("load average after:  {}", loadavg());
    print_tables(&results, pin);
    let left: Vec<String> = sizes
        .iter()
        .flat_map(|n| common::shm_files_of(&format!("bench-{}-n{n}", std::process::id())))
        .collect();
    if left.is_empty() {
        println!("/dev/shm: nothing of this bench left.");
    } else {
        println!("/dev/shm: LEFT BEHIND: {left:?}");
    }
    Ok(())
}

/// One measured round trip: refresh the private state buffer (as the sim's physics would,
/// outside the measurement), then time the transport. Returns nanoseconds.
fn round_trip(link: &mut dyn Transport, states: &mut [RobotState], tick: &mut u64) -> Res<u64> {
    *tick += 1;
    common::fill_states(states, *tick);
    let d: Duration = link.round_trip(*tick, states)?;
    Ok(d.as_nanos() as u64)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

fn print_tables(results: &[(usize, &str, Stats)], pin: Pin) {
    println!();
    println!("round trip, µs (pin={}):", pin.name());
    println!(
        "{:>6}  {:<12} {:>8} {:>9} {:>9} {:>9}   p50 of each round (min–max)",
        "N", "transport", "samples", "p50", "p99", "min"
    );
    for (n, name, s) in results {
        println!(
            "{:>6}  {:<12} {:>8} {:>9.1} {:>9.1} {:>9.1}   {:.1}–{:.1}",
            n,
            name,
            s.count,
            us(s.p50),
            us(s.p99),
            us(s.min),
            us(s.round_p50_min),
            us(s.round_p50_max)
        );
    }
    println!();
    println!("ratios (p50 ratio / p99 ratio; < 1 means iceoryx2 is faster):");
    println!(
        "{:>6}  {:<24} {:<24}",
        "N", "iceoryx2/unix-socket", "iceoryx2/threads"
    );
    let mut sizes: Vec<usize> = results.iter().map(|r| r.0).collect();
    sizes.dedup();
    for n in sizes {
        let get = |t: &str| results.iter().find(|r| r.0 == n && r.1 == t).map(|r| &r.2);
        let (Some(i), Some(u), Some(t)) = (get("iceoryx2"), get("unix-socket"), get("threads"))
        else {
            continue;
        };
        let ratio = |a: &Stats, b: &Stats| {
            format!(
                "{:.2} / {:.2}",
                a.p50 as f64 / b.p50 as f64,
                a.p99 as f64 / b.p99 as f64
            )
        };
        println!("{:>6}  {:<24} {:<24}", n, ratio(i, u), ratio(i, t));
    }
    println!();
    println!(
        "iceoryx2: the fleet's services, 2 processes, Listener::timed_wait on both sides.\n\
         unix-socket: 2 processes, one blocking write_all / read_exact per message.\n\
         threads: 1 process, crossbeam bounded(1); recv spins and yields briefly, then parks."
    );
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}
