//! `fleet plot`: draws a finished run from its results folder — `trajectories.png` (the arena,
//! obstacles, paths, goals, references, robots not done) and `errors.png` (error to the
//! reference or goal over time).
//!
//! The CSV is streamed and each series decimated as it is read (`decimate.rs`), so a fleet of
//! 10,000 robots over 1,500 ticks (15 M rows, 1.2 GB) is read in one pass in about 3 s, with
//! memory bounded by the budget below (≈ 60 MB), not by the file.
//!
//! Reading: `run_data.rs` (the folder, the summary, the tracks), `csv.rs` (rows),
//! `decimate.rs`, `bands.rs` (percentiles over the fleet). Drawing: `trajectories.rs` with
//! `view.rs` (extent, equal aspect, obstacle outlines), `errors.rs`, and what both use:
//! `axes.rs` (ticks, grid, labels), `legend.rs` (a panel beside the chart), `lines.rs`,
//! `palette.rs`, `font.rs` (the embedded font and the text drawn in it), `png_file.rs` (the
//! buffer drawn into, written as PNG).
//!
//! `fleet compare`'s picture of several runs, `compare.png`, is `compare.rs`, on the same
//! reading and helpers.

mod axes;
mod bands;
mod compare;
mod csv;
mod decimate;
mod errors;
mod font;
mod legend;
mod lines;
mod palette;
mod png_file;
mod run_data;
pub mod study_chart;
mod trajectories;
mod view;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use fleet_protocol::results::Summary;

use run_data::Budget;

/// The images `plot_run` wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotFiles {
    pub trajectories: PathBuf,
    pub errors: PathBuf,
}

/// Pixel sizes of the two images (width, height).
pub const TRAJECTORIES_SIZE: (u32, u32) = trajectories::SIZE;
pub const ERRORS_SIZE: (u32, u32) = errors::SIZE;
/// … and of `fleet compare`'s compare.png.
pub const COMPARE_SIZE: (u32, u32) = compare::SIZE;
/// The colour of the mark on a robot that collided (RGB).
pub const COLLIDED_MARK: [u8; 3] = [
    palette::COLLIDED.0,
    palette::COLLIDED.1,
    palette::COLLIDED.2,
];

const BUDGET: Budget = Budget {
    points_per_series: 1_500,
    // 16 bytes a point, twice (path and reference): ≤ 48 MB for any fleet.
    path_points: 1_500_000,
    error_lines: 50,
};

/// Reads `dir/summary.json` and `dir/trajectories.csv` and writes `dir/trajectories.png` and
/// `dir/errors.png`. Errors that are the user's input (no such folder, a missing file,
/// malformed CSV, a robot the summary lacks) are `commands::BadInput`.
pub fn plot_run(dir: &Path) -> Result<PlotFiles> {
    font::register()?;
    let run = run_data::read_run(dir, BUDGET)?;
    let files = PlotFiles {
        trajectories: dir.join("trajectories.png"),
        errors: dir.join("errors.png"),
    };
    trajectories::draw(&run, &files.trajectories)
        .with_context(|| format!("cannot draw {}", files.trajectories.display()))?;
    errors::draw(&run, &files.errors)
        .with_context(|| format!("cannot draw {}", files.errors.display()))?;
    Ok(files)
}

/// A run read for `fleet compare`'s picture (its summary and decimated tracks).
pub struct ComparedRun(run_data::RunData);

/// Reads `dir/summary.json` and `dir/trajectories.csv` for a picture of `runs` runs (each
/// kept to its share of the memory budget); bad input as `plot_run`'s.
pub fn read_compared(dir: &Path, runs: usize) -> Result<ComparedRun> {
    let runs = runs.max(1);
    let budget = Budget {
        points_per_series: BUDGET.points_per_series,
        path_points: BUDGET.path_points / runs,
        error_lines: compare::LINES_UP_TO,
    };
    Ok(ComparedRun(run_data::read_run(dir, budget)?))
}

/// Draws compare.png of `runs` (short name, run), the first run's arena under all of them.
pub fn draw_compare(runs: &[(&str, &ComparedRun)], out: &Path) -> Result<()> {
    font::register()?;
    let shown: Vec<compare::Shown<'_>> = runs
        .iter()
        .map(|(name, run)| compare::Shown { name, run: &run.0 })
        .collect();
    compare::draw(&shown, out).with_context(|| format!("cannot draw {}", out.display()))
}

/// "12 robots, 11/12 done, duration, 60.0 s" (", 3 collisions" when there were any)
fn outcome(s: &Summary) -> String {
    let done = s.per_robot.iter().filter(|r| r.done).count();
    let n = s.per_robot.len();
    let robots = if n == 1 { "robot" } else { "robots" };
    let collisions = match s.collisions {
        0 => String::new(),
        1 => ", 1 collision".to_owned(),
        k => format!(", {k} collisions"),
    };
    format!(
        "{n} {robots}, {done}/{n} done, {}, {:.1} s{collisions}",
        s.ended_by, s.sim_time_s
    )
}

/// trajectories.png's title: "park-small — 4 robots, 4/4 done, all-done, 12.3 s"
fn title(s: &Summary) -> String {
    format!("{} — {}", s.scenario, outcome(s))
}
