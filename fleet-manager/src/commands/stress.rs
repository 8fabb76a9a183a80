//! `fleet stress`: run a scenario in realtime at growing fleet sizes and find the largest one
//! that holds real time. A size *held* when its `fleet run` exited 0, its run ended by its
//! duration after every tick of it (not interrupted, not cut short by a failed write), its
//! controller was never restarted, and it had zero deadline misses and zero sim overruns.
//!
//! The sizes: `--robots` lists them; otherwise a ramp from `--start` doubling up to
//! `--max-robots` (run last when doubling would pass it), stopped at the first size that does
//! not hold, then bisection between the last that held and it. The verdict line says what
//! the sizes showed, and only that ([`verdict`]): "all sizes held" when none failed, the
//! largest that held otherwise, and the sizes that did not hold or did not run.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, Result};
use fleet_protocol::results::{EndReason, Summary};
use fleet_protocol::results_file::create_result_file;
use fleet_protocol::scenario::limits::MAX_SUMMARY_BYTES;
use fleet_protocol::scenario::read::read_bounded;
use fleet_protocol::scenario::{Mode, Overrides};
use fleet_protocol::shutdown;
use serde::Serialize;

use super::{scenario_arg, BadInput};
use crate::cli::StressArgs;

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
    ended_by: EndReason,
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
    /// Every size that ran held (and at least one ran): the largest in real time may be more
    /// than any size tried.
    all_held: bool,
    /// The controller program every size ran (`builtin` or its words).
    controller: String,
    /// The verdict line printed at the end.
    verdict: String,
}

/// Which sizes to run: the `--robots` list, or the ramp.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Plan {
    Sizes(Vec<usize>),
    Ramp { start: usize, cap: usize },
}

/// What one size came to: `Some(held)`, or None when it did not run (e.g. the arena holds
/// fewer robots; its log says why).
type Outcome = (usize, Option<bool>);

impl Plan {
    /// Runs the plan's sizes through `try_size` until it is done or `stopped` says so; the
    /// outcomes in the order run.
    fn run(
        &self,
        mut try_size: impl FnMut(usize) -> Result<Option<bool>>,
        stopped: impl Fn() -> bool,
    ) -> Result<Vec<Outcome>> {
        let mut outcomes = Vec::new();
        let mut tried = |n: usize, outcomes: &mut Vec<Outcome>| -> Result<Option<bool>> {
            let r = try_size(n)?;
            outcomes.push((n, r));
            Ok(r)
        };
        match *self {
            Plan::Sizes(ref sizes) => {
                for &n in sizes {
                    if stopped() || tried(n, &mut outcomes)?.is_none() {
                        break;
                    }
                }
            }
            Plan::Ramp { start, cap } => {
                // Doubling up to the cap (the cap itself last), then bisection between the
                // last size that held and the first that did not, to within 5% (or a tenth of
                // the start, for small ramps: 100 robots from the default 1000).
                let (mut good, mut bad) = (0usize, None);
                let mut n = start.min(cap);
                while !stopped() {
                    match tried(n, &mut outcomes)? {
                        Some(true) => good = n,
                        _ => {
                            bad = Some(n);
                            break;
                        }
                    }
                    if n >= cap {
                        break;
                    }
                    n = n.saturating_mul(2).min(cap);
                }
                if let Some(mut hi) = bad {
                    let mut lo = good;
                    while hi - lo > (lo / 20).max(start / 10).max(1) && !stopped() {
                        let mid = (lo + hi) / 2;
                        match tried(mid, &mut outcomes)? {
                            Some(true) => lo = mid,
                            _ => hi = mid,
                        }
                    }
                }
            }
        }
        Ok(outcomes)
    }
}

/// The last line of `fleet stress`: what the sizes that ran showed, and nothing more. With no
/// size failed it says "all sizes held" (the largest fleet in real time is then at least the
/// largest size tried, not that size), else the largest that held and which did not.
fn verdict(plan: &Plan, outcomes: &[Outcome], interrupted: bool) -> String {
    const HELD: &str = "(zero deadline misses, zero overruns)";
    let list = |pick: &dyn Fn(Option<bool>) -> bool| -> Vec<String> {
        outcomes
            .iter()
            .filter(|(_, r)| pick(*r))
            .map(|(n, _)| n.to_string())
            .collect()
    };
    let held = list(&|r| r == Some(true));
    let failed = list(&|r| r == Some(false));
    let not_run = list(&|r| r.is_none());
    let largest = outcomes
        .iter()
        .filter(|(_, r)| *r == Some(true))
        .map(|(n, _)| *n)
        .max();
    let prefix = if interrupted { "interrupted: " } else { "" };
    if outcomes.is_empty() {
        return format!("{prefix}no size ran");
    }
    if failed.is_empty() && not_run.is_empty() {
        let largest = largest.unwrap_or(0);
        return match plan {
            Plan::Ramp { cap, .. } if !interrupted && largest >= *cap => format!(
                "all sizes held real time {HELD} up to --max-robots {cap}: the largest fleet in \
                 real time is at least {largest} robots"
            ),
            _ if interrupted => format!(
                "{prefix}every size that ran held real time {HELD}: {} robots",
                held.join(", ")
            ),
            _ => format!(
                "all sizes held real time {HELD}: {} robots",
                held.join(", ")
            ),
        };
    }
    let mut line = match largest {
        Some(n) => format!("{prefix}largest fleet in real time {HELD}: {n} robots"),
        None => format!("{prefix}no size held real time {HELD}"),
    };
    if !failed.is_empty() {
        line += &format!("; did not hold: {}", failed.join(", "));
    }
    if !not_run.is_empty() {
        line += &format!("; did not run: {} (see robots-N.log)", not_run.join(", "));
    }
    line
}

pub fn execute(args: &StressArgs) -> Result<u8> {
    if args.robots.contains(&0) {
        return Err(BadInput("--robots: fleet sizes must be at least 1".into()).into());
    }
    if args.robots.is_empty() && args.start > args.max_robots {
        return Err(BadInput(format!(
            "--start {} is above --max-robots {}: the ramp would have no size (the ramp's cap \
             is {} unless --max-robots says otherwise)",
            args.start,
            args.max_robots,
            crate::cli::RAMP_CAP
        ))
        .into());
    }
    // The scenario must be good before anything runs, as each size will run it (realtime, this
    // duration: a file with `timing.pipeline = true` is refused here, naming it), and every size
    // asked for within bounds.
    let overrides = Overrides {
        mode: Some(Mode::Realtime),
        sets: run_sets(args),
        ..Default::default()
    };
    let mut resolved = match &args.scenario {
        Some(path) => fleet_protocol::scenario::load(path, &overrides)?,
        None => fleet_protocol::scenario::parse(
            scenario_arg::BUILT_IN_STRESS,
            "the built-in stress scenario",
            "stress",
            &overrides,
        )?,
    };
    // The controller every size runs, checked as `fleet run` checks it (a program that cannot
    // be started, or --controller beside [[controllers]], is exit 2 before any size runs).
    super::run::choose_program_from(
        args.controller.as_deref(),
        args.controller_bin.as_deref(),
        &mut resolved,
    )?;
    let controller = if resolved.explicit_groups {
        "per group ([[controllers]])".to_owned()
    } else {
        resolved.controller_program.to_string()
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
    println!(
        "fleet: stress scenario {}, controller {}",
        scenario.display(),
        crate::escape::escaped(&controller)
    );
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
        all_held: false,
        controller,
        verdict: String::new(),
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
    let plan = if args.robots.is_empty() {
        Plan::Ramp {
            start: args.start,
            cap: args.max_robots,
        }
    } else {
        Plan::Sizes(args.robots.clone())
    };
    let outcomes = plan.run(|n| run(n, &mut report), || shutdown::requested().is_some())?;
    report.all_held = !outcomes.is_empty() && outcomes.iter().all(|(_, r)| *r == Some(true));
    report.verdict = verdict(&plan, &outcomes, shutdown::requested().is_some());
    write_report(&out, &report)?;
    println!("{} ({})", report.verdict, out.join("stress.json").display());
    Ok(shutdown::requested().map_or(0, shutdown::exit_code_for))
}

fn write_report(out: &Path, report: &StressReport) -> Result<()> {
    let path = out.join("stress.json");
    let text = serde_json::to_string_pretty(report)? + "\n";
    create_result_file(&path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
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
        && s.ended_by == EndReason::Duration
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
    let log = create_result_file(&out.join(format!("robots-{n}.log")))?;
    let mut command = Command::new(std::env::current_exe()?);
    command.arg("run").arg(scenario);
    // The same controller flags as given (this process's folder is the child's, so relative
    // paths name the same files).
    if let Some(text) = &args.controller {
        command.args(["--controller", text]);
    }
    if let Some(path) = &args.controller_bin {
        command.arg("--controller-bin").arg(path);
    }
    let status = command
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
    let Ok(text) = read_bounded(&dir.join("summary.json"), MAX_SUMMARY_BYTES, "a summary") else {
        eprintln!(
            "fleet stress: {n} robots did not run (fleet run {}; see {})",
            crate::launch::describe(status),
            out.join(format!("robots-{n}.log")).display()
        );
        return Ok(None);
    };
    let s = Summary::from_json(&text).context("summary.json")?;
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

    /// The sizes a plan runs when every size up to `limit` holds (and every one above does
    /// not), with the verdict.
    fn ramp_against(plan: &Plan, limit: usize) -> (Vec<usize>, String) {
        let outcomes = plan.run(|n| Ok(Some(n <= limit)), || false).unwrap();
        let sizes = outcomes.iter().map(|(n, _)| *n).collect();
        (sizes, verdict(plan, &outcomes, false))
    }

    #[test]
    fn the_ramp_doubles_from_start_and_runs_the_cap_last() {
        let plan = Plan::Ramp {
            start: 1000,
            cap: 5000,
        };
        let (sizes, line) = ramp_against(&plan, usize::MAX);
        assert_eq!(sizes, [1000, 2000, 4000, 5000]);
        assert!(
            line.starts_with("all sizes held real time")
                && line.contains("up to --max-robots 5000")
                && line.contains("at least 5000 robots"),
            "{line}"
        );
        // The defaults are the ramp of before: 1000 to 64,000 by doubling.
        let plan = Plan::Ramp {
            start: crate::cli::RAMP_START,
            cap: crate::cli::RAMP_CAP,
        };
        let (sizes, _) = ramp_against(&plan, usize::MAX);
        assert_eq!(sizes, [1000, 2000, 4000, 8000, 16000, 32000, 64000]);
        // A start at the cap runs the one size.
        let (sizes, _) = ramp_against(&Plan::Ramp { start: 7, cap: 7 }, usize::MAX);
        assert_eq!(sizes, [7]);
    }

    #[test]
    fn the_ramp_stops_at_the_first_failure_and_bisects_to_within_5_percent() {
        let plan = Plan::Ramp {
            start: 1000,
            cap: 64_000,
        };
        let (sizes, line) = ramp_against(&plan, 5300);
        assert_eq!(&sizes[..4], [1000, 2000, 4000, 8000], "{sizes:?}");
        let largest = sizes.iter().copied().filter(|&n| n <= 5300).max().unwrap();
        assert!(
            5300 - largest <= 5300 / 20 + 1,
            "{largest} of 5300: {sizes:?}"
        );
        assert!(
            line.starts_with(&format!(
                "largest fleet in real time (zero deadline misses, zero overruns): {largest} \
                 robots; did not hold: 8000"
            )),
            "{line}"
        );
        // A small ramp bisects to the robot (a tenth of --start is less than one).
        let (sizes, line) = ramp_against(&Plan::Ramp { start: 2, cap: 64 }, 11);
        assert!(sizes.contains(&11) && sizes.contains(&12), "{sizes:?}");
        assert!(line.contains(": 11 robots;"), "{line}");
    }

    #[test]
    fn explicit_sizes_that_all_held_say_so_and_never_claim_the_first_as_the_largest() {
        let plan = Plan::Sizes(vec![100, 50]);
        let (sizes, line) = ramp_against(&plan, usize::MAX);
        assert_eq!(sizes, [100, 50]);
        assert_eq!(
            line,
            "all sizes held real time (zero deadline misses, zero overruns): 100, 50 robots"
        );
        let (_, line) = ramp_against(&plan, 60);
        assert_eq!(
            line,
            "largest fleet in real time (zero deadline misses, zero overruns): 50 robots; did \
             not hold: 100"
        );
        let (_, line) = ramp_against(&plan, 10);
        assert_eq!(
            line,
            "no size held real time (zero deadline misses, zero overruns); did not hold: 100, 50"
        );
    }

    #[test]
    fn sizes_that_did_not_run_and_interruptions_are_said() {
        let plan = Plan::Sizes(vec![10, 20, 30]);
        // 20 does not run: the list stops there, as before.
        let outcomes = plan
            .run(|n| Ok((n != 20).then_some(true)), || false)
            .unwrap();
        assert_eq!(outcomes, [(10, Some(true)), (20, None)]);
        let line = verdict(&plan, &outcomes, false);
        assert!(
            line.contains(": 10 robots; did not run: 20"),
            "not all held: {line}"
        );
        let plan = Plan::Ramp { start: 1, cap: 8 };
        let line = verdict(&plan, &[(1, Some(true)), (2, Some(true))], true);
        assert!(
            line.starts_with("interrupted: every size that ran held")
                && !line.contains("up to --max-robots"),
            "{line}"
        );
        assert_eq!(verdict(&plan, &[], true), "interrupted: no size ran");
        // Stopped before the first size: nothing runs.
        let none = plan.run(|_| panic!("no size may run"), || true).unwrap();
        assert!(none.is_empty());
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
        for ended_by in [
            EndReason::Interrupted,
            EndReason::WriteFailed,
            EndReason::AllDone,
        ] {
            let s = Summary {
                ended_by,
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
