//! `fleet compare RUN_DIR...`: finished runs side by side; `fleet compare STUDY_DIR...`:
//! studies (`fleet sweep`'s folders) cell by cell. Every folder is read and checked before
//! anything is written: bad input (exit 2) leaves nothing behind, not even --out.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use fleet_protocol::results::Summary;

use super::BadInput;
use crate::cli::CompareArgs;
use crate::escape::{escaped, shown};
use crate::plot::{draw_compare, read_compared, ComparedRun};
use crate::study::compare::{csv, text, Column};
use crate::study::compare_studies::{self, is_study};
use crate::study::run_folder::{self, RunState};
use crate::study::run_names;

pub fn execute(args: &CompareArgs) -> Result<u8> {
    if args.runs.len() < 2 {
        return Err(BadInput("fleet compare needs two run folders or more".into()).into());
    }
    let studies: Vec<&PathBuf> = args.runs.iter().filter(|d| is_study(d)).collect();
    if studies.len() == args.runs.len() {
        return execute_studies(args);
    }
    if let Some(study) = studies.first() {
        return Err(BadInput(format!(
            "{} is a study (it holds study.csv) and the others are not all studies: compare \
             runs with runs, studies with studies",
            shown(study)
        ))
        .into());
    }
    let summaries = args
        .runs
        .iter()
        .map(|dir| finished(dir))
        .collect::<Result<Vec<_>>>()?;
    let names = run_names::unique(&args.runs);
    let columns: Vec<Column> = names
        .iter()
        .zip(&summaries)
        .map(|(name, s)| Column::of(name.clone(), s))
        .collect();
    // The picture needs every run's trajectories.csv; read (and checked) before writing.
    let no_csv: Vec<&PathBuf> = args
        .runs
        .iter()
        .filter(|d| std::fs::symlink_metadata(d.join("trajectories.csv")).is_err())
        .collect();
    let pictured: Option<Vec<ComparedRun>> = if no_csv.is_empty() {
        let n = args.runs.len();
        Some(
            args.runs
                .iter()
                .map(|d| read_compared(d, n))
                .collect::<Result<_>>()?,
        )
    } else {
        None
    };

    let out = args.out.clone().unwrap_or_else(|| default_out(&names));
    make_out(&out)?;
    let csv_path = out.join("compare.csv");
    write_file(&csv_path, csv(&columns).as_bytes())?;
    let png_path = out.join("compare.png");
    if let Some(runs) = &pictured {
        let shown_runs: Vec<(&str, &ComparedRun)> =
            names.iter().map(String::as_str).zip(runs).collect();
        draw_compare(&shown_runs, &png_path)?;
    }

    for ((name, dir), s) in names.iter().zip(&args.runs).zip(&summaries) {
        println!(
            "{}: {} ({}, {} robots, ended by {} at {:.1} s)",
            escaped(name),
            shown(dir),
            escaped(&s.scenario),
            s.per_robot.len(),
            s.ended_by,
            s.sim_time_s
        );
    }
    println!();
    print!("{}", escaped_table(&text(&columns)));
    println!();
    let mut scenarios: Vec<&str> = summaries.iter().map(|s| s.scenario.as_str()).collect();
    scenarios.sort_unstable();
    scenarios.dedup();
    if scenarios.len() > 1 {
        println!(
            "note: the runs are of different scenarios ({}); the picture's arena is the first run's",
            escaped(&scenarios.join(", "))
        );
    }
    println!("{}", shown(&csv_path));
    match no_csv.first() {
        None => println!("{}", shown(&png_path)),
        Some(dir) => println!(
            "no compare.png: {} has no trajectories.csv (was it made with --record-every 0?)",
            shown(dir)
        ),
    }
    Ok(0)
}

/// Studies side by side, cell by cell: the tables and compare.csv (no picture).
fn execute_studies(args: &CompareArgs) -> Result<u8> {
    let studies = args
        .runs
        .iter()
        .map(|d| compare_studies::read(d))
        .collect::<Result<Vec<_>>>()?;
    for (dir, study) in args.runs.iter().zip(&studies).skip(1) {
        if study.settings != studies[0].settings {
            return Err(BadInput(format!(
                "{} varies {} and {} varies {}: studies are compared cell by cell, so they \
                 must vary the same settings",
                shown(dir),
                settings_list(&study.settings),
                shown(&args.runs[0]),
                settings_list(&studies[0].settings)
            ))
            .into());
        }
    }
    let names = run_names::unique(&args.runs);
    let out = args.out.clone().unwrap_or_else(|| default_out(&names));
    make_out(&out)?;
    let csv_path = out.join("compare.csv");
    write_file(&csv_path, compare_studies::csv(&studies, &names).as_bytes())?;
    for ((name, dir), study) in names.iter().zip(&args.runs).zip(&studies) {
        let runs: usize = study.cells.iter().map(|c| c.runs).sum();
        println!(
            "{}: {} (a study: {runs} runs in {} cells)",
            escaped(name),
            shown(dir),
            study.cells.len()
        );
    }
    println!();
    print!(
        "{}",
        escaped_table(&compare_studies::text(&studies, &names))
    );
    println!("{}", shown(&csv_path));
    println!("no compare.png for studies: compare two of their runs' folders for a picture");
    Ok(0)
}

fn settings_list(settings: &[String]) -> String {
    if settings.is_empty() {
        "no setting".into()
    } else {
        escaped(&settings.join(", ")).into_owned()
    }
}

/// The summary of the finished run in `dir`; else bad input naming the folder and why.
fn finished(dir: &Path) -> Result<Summary> {
    match run_folder::read(dir) {
        RunState::Finished(s) => Ok(*s),
        RunState::Missing if dir.exists() => {
            Err(BadInput(format!("{} is not a folder", shown(dir))).into())
        }
        RunState::Missing => Err(BadInput(format!("{}: no such folder", shown(dir))).into()),
        RunState::Failed(_) if dir.join("study.json").exists() => Err(BadInput(format!(
            "{} is a study without its study.csv (not collected yet?): a study is compared \
             by its study.csv, a run by its summary.json",
            shown(dir)
        ))
        .into()),
        RunState::Failed(why) => {
            Err(BadInput(format!("{} is not a finished run: {why}", shown(dir))).into())
        }
    }
}

/// The table's lines with control characters escaped (the names come from paths).
fn escaped_table(table: &str) -> String {
    table.lines().map(|l| format!("{}\n", escaped(l))).collect()
}

/// runs/compare-<A>-vs-<B>…: the names, each character a file name may not want (a slash,
/// a space, a control character) made `_`, and no longer than a file name should be.
fn default_out(names: &[String]) -> PathBuf {
    let joined: String = names
        .join("-vs-")
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || matches!(c, '-' | '_' | '.' | '#' | '+' | '=') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut name = format!("compare-{joined}");
    if name.len() > 120 {
        let mut end = 120;
        while !name.is_char_boundary(end) {
            end -= 1;
        }
        name.truncate(end);
    }
    Path::new("runs").join(name)
}

/// Creates the --out folder if needed: something there that is not a folder is bad input.
fn make_out(out: &Path) -> Result<()> {
    if std::fs::symlink_metadata(out).is_ok_and(|m| !m.is_dir()) && !out.is_dir() {
        return Err(BadInput(format!("--out {} is not a folder", shown(out))).into());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", shown(out)))
}

/// Writes `bytes` to `path` (never through a link; see `results_file`).
fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut file = fleet_protocol::results_file::create_result_file(path)
        .with_context(|| format!("cannot write {}", shown(path)))?;
    file.write_all(bytes)
        .and_then(|()| file.flush())
        .with_context(|| format!("cannot write {}", shown(path)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_folder_is_named_by_the_runs_and_safe_as_a_file_name() {
        let names = |n: &[&str]| default_out(&n.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert_eq!(
            names(&["base", "k1-0.5"]),
            Path::new("runs/compare-base-vs-k1-0.5")
        );
        assert_eq!(
            names(&["a/run", "b run\n"]),
            Path::new("runs/compare-a_run-vs-b_run_")
        );
        let long = "x".repeat(200);
        let out = names(&[&long, "é"]);
        let file = out.file_name().unwrap().to_str().unwrap();
        assert!(
            file.len() <= 120 && file.starts_with("compare-xxx"),
            "{file}"
        );
    }
}
