//! `fleet sweep STUDY`: a study's runs, run here several at once (or written as a plan for a
//! cluster, `--plan`), and its tables and picture (`--collect` alone builds those).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use fleet_protocol::shutdown;
use serde_json::json;

use super::BadInput;
use crate::cli::SweepArgs;
use crate::escape::shown;
use crate::out_dir;
use crate::study::collect::{self, Collected};
use crate::study::pool::{self, Job};
use crate::study::runs::{self, PlannedRun};
use crate::study::{file, plan_file};

pub fn execute(args: &SweepArgs) -> Result<u8> {
    let started = Instant::now();
    let study = file::load(&args.study)?;
    let plan = runs::plan(&study);
    let refused = plan.iter().filter(|r| r.frozen.is_err()).count();
    if refused == plan.len() {
        let why = plan.first().and_then(|r| r.frozen.as_ref().err());
        return Err(BadInput(format!(
            "{}: no run of the study can run: {}",
            args.study.display(),
            why.map_or("", String::as_str)
        ))
        .into());
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&study.name));
    if dir.join("summary.json").exists() {
        return Err(BadInput(format!(
            "--out {}: it holds a run's results (summary.json), not a study's: choose another \
             folder (a study keeps its runs in DIR/runs/)",
            shown(&dir)
        ))
        .into());
    }
    // One sweep at a time on a folder; the lock goes when the sweep ends.
    let _lock = out_dir::claim(&dir, &format!("sweep {}", study.name), false)?;
    let dir = std::path::absolute(&dir).context("the study's folder")?;
    std::fs::create_dir_all(dir.join(runs::RUNS_FOLDER))
        .and_then(|()| std::fs::create_dir_all(dir.join("logs")))
        .with_context(|| format!("cannot create folders in {}", shown(&dir)))?;
    let program = std::env::current_exe().context("cannot find fleet's own executable")?;
    let (plan_txt, plan_json) = plan_file::render(&program, &study, &plan, &dir)?;
    collect::write(&dir, plan_file::PLAN_TXT, &plan_txt)?;
    collect::write(&dir, plan_file::PLAN_JSON, &plan_json)?;
    let plan_s = started.elapsed().as_secs_f64();
    if args.plan {
        print!("{plan_txt}");
        let said = match refused {
            0 => String::new(),
            n => format!(" ({n} refused by the scenario: --collect's rows say why)"),
        };
        let quoted = |p: &Path| {
            let text = p.display().to_string();
            shlex::try_quote(&text).map_or(text.clone(), |q| q.into_owned())
        };
        eprintln!(
            "fleet sweep: {} runs planned in {}{said}; then: fleet sweep {} --out {} --collect",
            plan.len() - refused,
            shown(&dir.join(plan_file::PLAN_TXT)),
            quoted(&args.study),
            quoted(&dir)
        );
        return Ok(0);
    }
    let jobs = args
        .jobs
        .map(usize::from)
        .or(study.jobs)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let mut ran = None;
    let runs_started = Instant::now();
    if !args.collect {
        let (todo, skipped) = to_run(&plan, &dir);
        println!(
            "fleet sweep: study {}: {} runs ({} cells × {} seeds), {jobs} at once, in {}",
            study.name,
            plan.len(),
            study.cells(),
            study.seeds.len(),
            shown(&dir)
        );
        let list = todo
            .into_iter()
            .map(|run| Job {
                name: run.name.clone(),
                args: run.run_args(&study, &dir),
                log: dir.join("logs").join(format!("{}.log", run.name)),
                dir: dir.join(run.relative_dir()),
            })
            .collect();
        ran = Some((pool::run_all(&program, list, jobs, skipped)?, skipped));
    }
    let runs_s = runs_started.elapsed().as_secs_f64();
    let interrupted = shutdown::requested();
    let collected = collect::collect(&study, &plan, &dir, args.no_plot, |c| match ran {
        None => serde_json::Value::Null,
        Some((tally, skipped)) => json!({
            "jobs": jobs,
            "runs_run": tally.finished + tally.failed,
            "runs_skipped": skipped,
            "runs_not_started": tally.not_started,
            "plan_s": plan_s,
            "runs_s": runs_s,
            "tables_s": c.tables_s,
            "plot_s": c.plot_s,
        }),
    })?;
    report(
        &dir,
        &collected,
        ran.is_some().then_some((plan_s, runs_s)),
        args.no_plot,
    );
    Ok(match interrupted {
        Some(signal) => shutdown::exit_code_for(signal),
        None if collected.failed + collected.missing > 0 => super::EXIT_FAILED,
        None => 0,
    })
}

/// The runs still to run, and how many are done already (finished with the same scenario).
fn to_run<'a>(plan: &'a [PlannedRun], dir: &Path) -> (Vec<&'a PlannedRun>, usize) {
    let runnable: Vec<&PlannedRun> = plan.iter().filter(|r| r.frozen.is_ok()).collect();
    let todo: Vec<&PlannedRun> = runnable
        .iter()
        .copied()
        .filter(|r| !runs::already_done(r, &dir.join(r.relative_dir())))
        .collect();
    let skipped = runnable.len() - todo.len();
    (todo, skipped)
}

fn report(dir: &Path, c: &Collected, timed: Option<(f64, f64)>, no_plot: bool) {
    let mut line = format!("fleet sweep: {} finished", c.finished);
    if c.failed > 0 {
        line += &format!(", {} FAILED (study.csv's `why`; logs/)", c.failed);
    }
    if c.missing > 0 {
        line += &format!(", {} missing", c.missing);
    }
    println!("{line}");
    if let Some((plan_s, runs_s)) = timed {
        let own = plan_s + c.tables_s + c.plot_s;
        println!(
            "  runs {runs_s:.2} s; the study's own work {own:.3} s (plan {plan_s:.3}, tables \
             {:.3}, picture {:.3})",
            c.tables_s, c.plot_s
        );
    }
    let picture = if no_plot { "" } else { ", study.png" };
    println!(
        "  results: {} (study.csv, cells.csv, timings.csv, study.json{picture})",
        shown(dir)
    );
}
