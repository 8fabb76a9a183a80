//! `fleet stress`: run a scenario in realtime at growing fleet sizes and find the largest one
//! that holds real time. A size *held* when its `fleet run` exited 0, its run ended by its
//! duration after every tick of it (not interrupted, not cut short by a failed write), its
//! controller was never restarted, and it had zero deadline misses and zero sim overruns.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, Result};
use fleet_protocol::results::Summary;
use fleet_protocol::scenario::{Mode, Overrides};
use fleet_protocol::shutdown;
use serde::Serialize;

use super::{scenario_arg, BadInput};
use crate::cli::StressArgs;

/// The doubling ramp starts here and stops at the first size with misses (or this cap).
const RAMP_START: usize = 1000;
const RAMP_CAP: usize = 64_000;

#[derive(Debug, Serialize)]
struct RoundTrip {
    p50: f64,
    p99: f64,
    max: f64,
}

#[derive(Debug, Serialize)]
struct Jitter {
    p99: f64,
}

#[derive(Debug, Serialize)]
struct Cpu {
    sim: f64,
    controller: f64,
}

#[derive(Debug, Serialize)]
struct SizeResult {
    robots: usize,
    deadline_misses: u64,
    sim_overruns: u64,
    round_trip_us: RoundTrip,
    tick_jitter_us: Jitter,
    cpu_percent: Cpu,
    /// Peak RSS of the sim, the controller and the manager, added up.
    peak_rss_mb: f64,
    shm_mb: f64,
    realtime_factor: f64,
    /// Ticks the run simulated, of `expected_ticks` (its duration's).
    ticks: u64,
    expected_ticks: u64,
    /// Why the run ended (`summary.json`'s `ended_by`).
    ended_by: String,
    /// Real time held: the run exited 0 and ended by its duration after every tick, without a
    /// controller restart, with zero deadline misses and zero sim overruns ([`held`]).
    held: bool,
    run_dir: String,
}

#[derive(Debug, Serialize)]
struct StressReport {
    scenario: String,
    seconds: f64,
    pin: String,
    sizes: Vec<SizeResult>,
    /// The largest size that held real time ([`held`]): a whole run with zero deadline misses
    /// and zero sim overruns (a sim that cannot finish a tick's physics within the tick is not
    /// real time either, whatever its controller does). 0 if none did.
    max_robots: usize,
}

pub fn execute(args: &StressArgs) -> Result<u8> {
    if args.robots.contains(&0) {
        return Err(BadInput("--robots: fleet sizes must be at least 1".into()).into());
    }
    // The scenario must be good before anything runs, as each size will run it (realtime, this
    // duration: a file with `timing.pipeline = true` is refused here, naming it), and every size
    // asked for within bounds.
    let overrides = Overrides {
        mode: Some(Mode::Realtime),
        sets: run_sets(args),
        ..Default::default()
    };
    let resolved = match &args.scenario {
        Some(path) => fleet_protocol::scenario::load(path, &overrides)?,
        None => fleet_protocol::scenario::parse(
            scenario_arg::BUILT_IN_STRESS,
            "the built-in stress scenario",
            "stress",
            &overrides,
        )?,
    };
    let expected_ticks = resolved.total_ticks();
    let max = fleet_protocol::scenario::limits::MAX_ROBOTS;
    if let Some(n) = args.robots.iter().find(|n| **n > max) {
        return Err(BadInput(format!(
            "--robots {n}: over the limit of {} robots per run",
            fleet_protocol::scenario::limits::count(max)
        ))
        .into());
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from("runs").join(format!("stress-{stamp}"))
    });
    std::fs::create_dir_all(&out)
        .map_err(|e| BadInput(format!("cannot create {}: {e}", out.display())))?;
    let scenario = scenario_arg::stress_file(args.scenario.as_deref(), &out).map_err(|e| {
        anyhow::anyhow!(
            "cannot write the stress scenario into {}: {e}",
            out.display()
        )
    })?;
    println!("fleet: stress scenario {}", scenario.display());
    println!(
        "{:>8} {:>7} {:>8} {:>10} {:>10} {:>10} {:>10} {:>7} {:>7} {:>8} {:>7} {:>6} {:>5}",
        "robots",
        "misses",
        "overruns",
        "rtt p50",
        "rtt p99",
        "rtt max",
        "jit p99",
        "sim %",
        "ctl %",
        "rss MB",
        "shm MB",
        "rtf",
        "held"
    );
    let mut report = StressReport {
        scenario: scenario.display().to_string(),
        seconds: args.seconds,
        pin: args.pin.as_str().to_owned(),
        sizes: Vec::new(),
        max_robots: 0,
    };
    let run = |n: usize, report: &mut StressReport| -> Result<Option<bool>> {
        let Some(r) = run_size(args, &scenario, &out, n, expected_ticks)? else {
            return Ok(None);
        };
        println!(
            "{:>8} {:>7} {:>8} {:>8.1}µs {:>8.1}µs {:>8.1}µs {:>8.1}µs {:>7.1} {:>7.1} {:>8.1} {:>7.1} {:>6.2} {:>5}",
            r.robots, r.deadline_misses, r.sim_overruns, r.round_trip_us.p50, r.round_trip_us.p99, r.round_trip_us.max,
            r.tick_jitter_us.p99, r.cpu_percent.sim, r.cpu_percent.controller, r.peak_rss_mb, r.shm_mb, r.realtime_factor,
            if r.held { "yes" } else { "no" }
        );
        let held = r.held;
        if held {
            report.max_robots = report.max_robots.max(n);
        }
        report.sizes.push(r);
        write_report(&out, report)?;
        Ok(Some(held))
    };
    if !args.robots.is_empty() {
        for &n in &args.robots {
            if shutdown::requested().is_some() || run(n, &mut report)?.is_none() {
                break;
            }
        }
    } else {
        // Doubling ramp, then bisection between the last size that held and the first that
        // did not, to within 5%.
        let (mut good, mut bad) = (0usize, None);
        let mut n = RAMP_START;
        while n <= RAMP_CAP && shutdown::requested().is_none() {
            match run(n, &mut report)? {
                Some(true) => good = n,
                Some(false) => {
                    bad = Some(n);
                    break;
                }
                None => {
                    bad = Some(n);
                    break;
                }
            }
            n *= 2;
        }
        if let Some(mut hi) = bad {
            let mut lo = good;
            while hi - lo > (lo / 20).max(100) && shutdown::requested().is_none() {
                let mid = (lo + hi) / 2;
                match run(mid, &mut report)? {
                    Some(true) => lo = mid,
                    _ => hi = mid,
                }
            }
        }
    }
    write_report(&out, &report)?;
    println!(
        "largest fleet in real time (zero deadline misses, zero overruns): {} robots ({})",
        report.max_robots,
        out.join("stress.json").display()
    );
    Ok(shutdown::requested().map_or(0, shutdown::exit_code_for))
}

fn write_report(out: &Path, report: &StressReport) -> Result<()> {
    let path = out.join("stress.json");
    std::fs::write(&path, serde_json::to_string_pretty(report)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

/// The `--set`s every size runs with: the stress duration, and no early stop.
fn run_sets(args: &StressArgs) -> Vec<String> {
    vec![
        format!("scenario.duration={}", args.seconds),
        "scenario.stop-when-done=false".to_owned(),
    ]
}

/// Whether a size held real time: its `fleet run` exited 0 (`run_ok`), the run ended by its
/// duration after all `expected_ticks` (a run interrupted, cut short by a failed write or
/// failed after a few ticks proves nothing), its controller was never restarted, and every
/// tick's commands came on time with the sim never behind its clock (a sim that cannot finish
/// a tick's physics within the tick is not real time, whatever its controller does).
fn held(run_ok: bool, s: &Summary, expected_ticks: u64) -> bool {
    run_ok
        && s.ended_by == "duration"
        && s.ticks >= expected_ticks
        && s.controller_restarts.unwrap_or(0) == 0
        && s.deadline_misses == 0
        && s.sim_overruns == 0
}

/// One realtime run of `n` robots through `fleet run`; None when that size cannot run (e.g.
/// the arena holds fewer robots).
fn run_size(
    args: &StressArgs,
    scenario: &Path,
    out: &Path,
    n: usize,
    expected_ticks: u64,
) -> Result<Option<SizeResult>> {
    let dir = out.join(format!("robots-{n}"));
    let log = std::fs::File::create(out.join(format!("robots-{n}.log")))?;
    let status = Command::new(std::env::current_exe()?)
        .arg("run")
        .arg(scenario)
        .args([
            "--robots",
            &n.to_string(),
            "--mode",
            "realtime",
            "--record-every",
            "0",
        ])
        .args(
            run_sets(args)
                .iter()
                .flat_map(|set| ["--set", set.as_str()]),
        )
        .args(["--pin", args.pin.as_str()])
        .arg("--out")
        .arg(&dir)
        .arg("--overwrite") // robots-N is stress's own folder: a repeated ramp replaces it
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .status()
        .context("cannot start fleet run")?;
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
        eprintln!(
            "fleet stress: {n} robots did not run (fleet run {}; see {})",
            crate::launch::describe(status),
            out.join(format!("robots-{n}.log")).display()
        );
        return Ok(None);
    };
    let s: Summary = serde_json::from_str(&text).context("summary.json")?;
    let res = s.resources.unwrap_or_default();
    Ok(Some(SizeResult {
        robots: n,
        deadline_misses: s.deadline_misses,
        sim_overruns: s.sim_overruns,
        round_trip_us: RoundTrip {
            p50: s.round_trip_us.p50,
            p99: s.round_trip_us.p99,
            max: s.round_trip_us.max,
        },
        tick_jitter_us: Jitter {
            p99: s.tick_jitter_us.p99,
        },
        cpu_percent: Cpu {
            sim: res.cpu_percent_sim,
            controller: res.cpu_percent_controller,
        },
        peak_rss_mb: res.peak_rss_mb_sim + res.peak_rss_mb_controller + res.peak_rss_mb_manager,
        shm_mb: res.shm_mb,
        realtime_factor: s.realtime_factor,
        held: held(status.success(), &s, expected_ticks),
        ticks: s.ticks,
        expected_ticks,
        ended_by: s.ended_by,
        run_dir: dir.display().to_string(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A summary of a realtime run of 100 ticks that ended by its duration, as `fleet run`
    /// writes it, with no misses, overruns or restarts.
    fn whole_run() -> Summary {
        let p = r#"{"p50":1,"p99":2,"max":3}"#;
        serde_json::from_str(&format!(
            r#"{{"scenario":"t","robots":10,"mode":"realtime","physics_hz":200,"control_hz":50,
            "ticks":100,"sim_time_s":2,"wall_time_s":2,"realtime_factor":1,"deadline_misses":0,
            "sim_overruns":0,"watchdog_stops":0,"commands_rejected":0,"commands_clamped":0,
            "samples_ignored":{{"schema":0,"robot_count":0,"tick":0,"epoch":0}},"swaps":[],
            "controller_restarts":0,"round_trip_us":{p},"tick_jitter_us":{p},"sim_us":{p},
            "controller_us":{p},"all_done":false,"ended_by":"duration","per_robot":[]}}"#
        ))
        .unwrap()
    }

    #[test]
    fn a_whole_clean_run_holds() {
        assert!(held(true, &whole_run(), 100));
    }

    #[test]
    fn a_failed_short_or_troubled_run_never_holds() {
        let s = whole_run();
        assert!(!held(false, &s, 100), "fleet run exited non-zero");
        assert!(!held(true, &s, 101), "fewer ticks than the duration's");
        for ended_by in ["interrupted", "write-failed", "all-done"] {
            let s = Summary {
                ended_by: ended_by.into(),
                ..whole_run()
            };
            assert!(!held(true, &s, 100), "ended by {ended_by}");
        }
        let cases = [
            Summary {
                deadline_misses: 1,
                ..whole_run()
            },
            Summary {
                sim_overruns: 1,
                ..whole_run()
            },
            Summary {
                controller_restarts: Some(1),
                ..whole_run()
            },
        ];
        for s in cases {
            assert!(!held(true, &s, 100), "{s:?}");
        }
    }
}
