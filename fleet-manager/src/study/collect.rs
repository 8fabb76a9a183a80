//! `study.csv`, `cells.csv`, `timings.csv`, `study.json` and `study.png` from a study's run
//! folders: the one code path of a local sweep's end and of `fleet sweep --collect`.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};

use super::file::Study;
use super::run_folder::RunState;
use super::runs::PlannedRun;
use super::table::{self, RunRow};
use crate::plot::study_chart;

/// How the study's runs stand, and what the tables cost.
#[derive(Debug, Clone, Copy, Default)]
pub struct Collected {
    pub finished: usize,
    pub failed: usize,
    pub missing: usize,
    pub tables_s: f64,
    pub plot_s: f64,
}

/// Writes the tables (and the picture unless `no_plot`) into `dir`; `sweep` is what the sweep
/// measured, for study.json (`Null` when collecting).
pub fn collect(
    study: &Study,
    plan: &[PlannedRun],
    dir: &Path,
    no_plot: bool,
    sweep: impl FnOnce(&Collected) -> serde_json::Value,
) -> Result<Collected> {
    let started = Instant::now();
    let rows = table::rows(study, plan, dir);
    let cells = table::cells(study, &rows);
    let mut c = tally(&rows);
    write(dir, "study.csv", &table::study_csv(study, &rows))?;
    write(dir, "cells.csv", &table::cells_csv(study, &cells))?;
    write(dir, "timings.csv", &table::timings_csv(&rows))?;
    c.tables_s = started.elapsed().as_secs_f64();
    if !no_plot {
        let started = Instant::now();
        study_chart::draw(study, &rows, &cells, &dir.join("study.png"))
            .context("cannot draw study.png")?;
        c.plot_s = started.elapsed().as_secs_f64();
    }
    let json = table::study_json(study, &rows, &cells, sweep(&c));
    write(dir, "study.json", &json)?;
    Ok(c)
}

fn tally(rows: &[RunRow<'_>]) -> Collected {
    let mut c = Collected::default();
    for r in rows {
        match r.state {
            RunState::Finished(_) => c.finished += 1,
            RunState::Failed(_) => c.failed += 1,
            RunState::Missing => c.missing += 1,
        }
    }
    c
}

/// Writes `text` to `dir/name` whole or not at all.
pub fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    let path = dir.join(name);
    fleet_protocol::atomic_file::write(&path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}
