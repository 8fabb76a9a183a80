//! `fleet compare STUDY_DIR...`: studies compared cell by cell. A study folder holds
//! `study.csv` (written by `fleet sweep`): a row per run with the columns `run` (its folder,
//! relative to the study's), the varied settings, `seed`, `status`, `why`, then the metrics
//! by `Metric::name`. A cell is a distinct combination of the settings (the columns between
//! `run` and `seed`); its value of a metric is the mean over its finished runs that have one.

use std::path::Path;

use anyhow::Result;
use fleet_protocol::scenario::read::read_bounded;

use super::compare::Column;
use super::metrics::Metric;
use crate::commands::BadInput;
use crate::escape::shown;

/// The study's file in its folder.
pub const STUDY_CSV: &str = "study.csv";
/// A study.csv larger than this is refused (≈ 300,000 runs of 200 bytes).
const MAX_STUDY_BYTES: u64 = 64 << 20;

/// One study, read: the names of its settings and its cells in their first run's order.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    pub settings: Vec<String>,
    pub cells: Vec<Cell>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The settings' values, in `Study::settings`' order.
    pub key: Vec<String>,
    pub runs: usize,
    pub finished: usize,
    /// Each metric's mean over the finished runs that have it (`Metric::ALL`'s order).
    pub means: [Option<f64>; Metric::ALL.len()],
}

impl Cell {
    pub fn column(&self, name: &str) -> Column {
        Column::means(name, self.means)
    }
}

/// Whether `dir` is a study's folder (it holds study.csv and no run's summary.json).
pub fn is_study(dir: &Path) -> bool {
    dir.join(STUDY_CSV).is_file() && !dir.join("summary.json").exists()
}

/// Reads `dir/study.csv`; bad input (exit 2) when it cannot be read or is not a study's.
pub fn read(dir: &Path) -> Result<Study> {
    let path = dir.join(STUDY_CSV);
    let text = read_bounded(&path, MAX_STUDY_BYTES, "a study")
        .map_err(|e| BadInput(format!("{}: {e}", shown(dir))))?;
    parse(&text).map_err(|why| BadInput(format!("{}: {why}", shown(&path))).into())
}

/// A study from study.csv's text.
pub fn parse(text: &str) -> Result<Study, String> {
    let mut records = records(text)?.into_iter();
    let header = records.next().ok_or("it is empty")?;
    let column = |name: &str| header.iter().position(|h| h == name);
    if header.first().map(String::as_str) != Some("run") {
        return Err("its first column is not `run`".into());
    }
    let seed = column("seed").ok_or("it has no `seed` column")?;
    let status = column("status").ok_or("it has no `status` column")?;
    let metrics: Vec<(usize, usize)> = Metric::ALL
        .iter()
        .enumerate()
        .filter_map(|(k, m)| column(m.name()).map(|i| (k, i)))
        .collect();
    if metrics.is_empty() {
        return Err(format!(
            "it has no metric column (one of {})",
            super::metrics::names()
        ));
    }
    let settings = header[1..seed].to_vec();
    let mut cells: Vec<(Cell, [(f64, usize); Metric::ALL.len()])> = Vec::new();
    for (i, record) in records.enumerate() {
        if record.len() != header.len() {
            return Err(format!(
                "line {} has {} fields, the header {}",
                i + 2,
                record.len(),
                header.len()
            ));
        }
        let key: Vec<String> = record[1..seed].iter().map(|v| canonical(v)).collect();
        let at = match cells.iter().position(|(c, _)| c.key == key) {
            Some(at) => at,
            None => {
                let cell = Cell {
                    key,
                    runs: 0,
                    finished: 0,
                    means: [None; Metric::ALL.len()],
                };
                cells.push((cell, [(0.0, 0); Metric::ALL.len()]));
                cells.len() - 1
            }
        };
        let (cell, sums) = &mut cells[at];
        cell.runs += 1;
        if record[status] != "finished" {
            continue;
        }
        cell.finished += 1;
        for &(k, column) in &metrics {
            let value = match record[column].as_str() {
                "" => continue,
                "true" => 1.0,
                "false" => 0.0,
                v => v.parse::<f64>().map_err(|_| {
                    format!("line {}: {} is not a number: {v:?}", i + 2, header[column])
                })?,
            };
            sums[k].0 += value;
            sums[k].1 += 1;
        }
    }
    let cells = cells
        .into_iter()
        .map(|(mut cell, sums)| {
            cell.means = sums.map(|(sum, n)| (n > 0).then(|| sum / n as f64));
            cell
        })
        .collect();
    Ok(Study { settings, cells })
}

/// The cell's label: "k1=0.5, k2=1.2", or "every run" when nothing was varied.
pub fn label(settings: &[String], key: &[String]) -> String {
    if settings.is_empty() {
        return "every run".into();
    }
    settings
        .iter()
        .zip(key)
        .map(|(s, v)| format!("{s}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A setting's value as cells are matched by it: a number in one form (`1`, `1.0` and `1e0`
/// are one cell), anything else as written.
fn canonical(value: &str) -> String {
    match value.parse::<f64>() {
        Ok(v) if v.is_finite() => format!("{v}"),
        _ => value.to_owned(),
    }
}

/// Every study's cells (the first study's in its order, then those only later studies have),
/// each with its key and the cell of every study, in order (None where a study lacks it).
pub fn cells(studies: &[Study]) -> Vec<(&[String], Vec<Option<&Cell>>)> {
    let mut keys: Vec<&[String]> = Vec::new();
    for study in studies {
        for cell in &study.cells {
            if !keys.contains(&cell.key.as_slice()) {
                keys.push(&cell.key);
            }
        }
    }
    keys.into_iter()
        .map(|key| {
            let of = studies
                .iter()
                .map(|s| s.cells.iter().find(|c| c.key == key))
                .collect();
            (key, of)
        })
        .collect()
}

fn columns(names: &[String], of: &[Option<&Cell>]) -> Vec<Column> {
    names
        .iter()
        .zip(of)
        .map(|(name, cell)| match cell {
            Some(cell) => cell.column(name),
            None => Column::means(name.as_str(), [None; Metric::ALL.len()]),
        })
        .collect()
}

/// The terminal's tables: per cell, a line with its label and how many of each study's runs
/// finished, and the metrics' table (`compare::text`) of the cell's means.
pub fn text(studies: &[Study], names: &[String]) -> String {
    let settings = studies.first().map_or(&[][..], |s| &s.settings[..]);
    let mut out = String::new();
    for (key, of) in cells(studies) {
        let runs: Vec<String> = names
            .iter()
            .zip(&of)
            .map(|(name, cell)| match cell {
                Some(c) => format!("{name} {} of {} runs finished", c.finished, c.runs),
                None => format!("{name} has no such cell"),
            })
            .collect();
        out.push_str(&format!("{} — {}\n", label(settings, key), runs.join("; ")));
        out.push_str(&super::compare::text(&columns(names, &of)));
        out.push('\n');
    }
    out
}

/// compare.csv of studies: the settings' columns, then `compare::csv`'s; per cell a row
/// `runs_finished` (how many of the cell's runs finished, empty where a study lacks the cell)
/// and a row per metric of the cell's means.
pub fn csv(studies: &[Study], names: &[String]) -> String {
    let settings = studies.first().map_or(&[][..], |s| &s.settings[..]);
    let mut header = settings.to_vec();
    let empty = columns(names, &vec![None; names.len()]);
    header.extend(super::compare::csv_header(&empty));
    let mut out = super::compare::line(&header);
    for (key, of) in cells(studies) {
        let finished: Vec<Option<usize>> = of.iter().map(|c| c.map(|c| c.finished)).collect();
        let mut row = key.to_vec();
        row.push("runs_finished".into());
        row.extend(
            finished
                .iter()
                .map(|f| f.map(|f| f.to_string()).unwrap_or_default()),
        );
        for f in &finished[1..] {
            let d = match (finished[0], f) {
                (Some(a), Some(b)) => (*b as i64 - a as i64).to_string(),
                _ => String::new(),
            };
            row.extend([d, String::new()]);
        }
        out.push_str(&super::compare::line(&row));
        for metric_row in super::compare::csv_rows(&columns(names, &of)) {
            let mut row = key.to_vec();
            row.extend(metric_row);
            out.push_str(&super::compare::line(&row));
        }
    }
    out
}

/// CSV records (RFC 4180: quoted fields may hold commas, doubled quotes and line breaks);
/// a last line without its line break counts, a blank line does not.
fn records(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut out = Vec::new();
    let mut record = Vec::new();
    let mut field = String::new();
    let mut chars = text.chars().peekable();
    let (mut quoted, mut any) = (false, false);
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                c => field.push(c),
            }
            continue;
        }
        match c {
            '"' if field.is_empty() => {
                quoted = true;
                any = true;
            }
            ',' => {
                record.push(std::mem::take(&mut field));
                any = true;
            }
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                if any || !field.is_empty() {
                    record.push(std::mem::take(&mut field));
                    out.push(std::mem::take(&mut record));
                }
                any = false;
            }
            c => {
                field.push(c);
                any = true;
            }
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    if any || !field.is_empty() {
        record.push(field);
        out.push(record);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "run,controller.parking.k1,seed,status,why,all_done,done,makespan_s,\
        position_error_mean_m,position_error_max_m,tracking_rms_m,collisions,min_clearance_m\n";

    #[test]
    fn cells_are_the_settings_combinations_and_their_means_over_finished_runs() {
        let text = format!(
            "{HEADER}\
            k1-0.5/seed-1,0.5,1,finished,,true,36,27,0.04,0.05,,0,0.5\n\
            k1-0.5/seed-2,0.5,2,finished,,false,35,29,0.06,0.25,,2,0.25\n\
            k1-1/seed-1,1,1,failed,\"ended by interrupted, at 3 s\",,,,,,,,\n\
            k1-1/seed-2,1,2,finished,,true,36,,0.04,0.05,,1,\n"
        );
        let study = parse(&text).unwrap();
        assert_eq!(study.settings, ["controller.parking.k1"]);
        assert_eq!(study.cells.len(), 2);
        let (a, b) = (&study.cells[0], &study.cells[1]);
        assert_eq!(
            (a.key.as_slice(), a.runs, a.finished),
            (&["0.5".to_owned()][..], 2, 2)
        );
        assert_eq!(a.means[0], Some(0.5));
        assert_eq!(a.means[1], Some(35.5));
        assert_eq!(a.means[2], Some(28.0));
        assert_eq!(a.means[5], None, "no tracking");
        assert_eq!(a.means[6], Some(1.0));
        assert_eq!(a.means[7], Some(0.375));
        assert_eq!(
            (b.runs, b.finished),
            (2, 1),
            "the failed run is counted, not averaged"
        );
        assert_eq!(
            (b.means[0], b.means[2], b.means[7]),
            (Some(1.0), None, None)
        );
        assert_eq!(label(&study.settings, &b.key), "controller.parking.k1=1");
        assert_eq!(label(&[], &[]), "every run");
    }

    #[test]
    fn studies_are_compared_cell_by_cell_in_the_first_studys_order() {
        let row = |k1: &str, seed: u32, done: u32, collisions: u32| {
            format!("r,{k1},{seed},finished,,true,{done},20,0.04,0.05,,{collisions},0.5\n")
        };
        let a = parse(&format!(
            "{HEADER}{}{}{}",
            row("0.5", 1, 36, 0),
            row("0.5", 2, 36, 2),
            row("1", 1, 36, 0)
        ))
        .unwrap();
        let b = parse(&format!(
            "{HEADER}{}{}",
            row("1", 1, 35, 0),
            row("2", 1, 36, 4)
        ))
        .unwrap();
        let names = ["a".to_owned(), "b".to_owned()];
        let csv = csv(&[a.clone(), b.clone()], &names);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "controller.parking.k1,metric,a,b,b - a,b vs a");
        // Three cells (0.5, 1, 2), each a runs row and eight metric rows.
        assert_eq!(lines.len(), 1 + 3 * 9, "{csv}");
        assert_eq!(lines[1], "0.5,runs_finished,2,,,");
        assert_eq!(lines[2 + 6], "0.5,collisions,1,,,", "{csv}");
        assert_eq!(lines[10], "1,runs_finished,1,1,0,");
        assert_eq!(lines[12], "1,done,36,35,-1,worse");
        assert_eq!(lines[19], "2,runs_finished,,1,,");
        let text = text(&[a, b], &names);
        assert!(
            text.contains("controller.parking.k1=0.5 — a 2 of 2 runs finished; b has no such cell"),
            "{text}"
        );
        assert!(
            text.contains(
                "controller.parking.k1=1 — a 1 of 1 runs finished; b 1 of 1 runs finished"
            ),
            "{text}"
        );
    }

    #[test]
    fn a_file_that_is_not_a_study_is_refused_saying_why() {
        assert!(parse("").unwrap_err().contains("empty"));
        assert!(parse("x,seed,status\n").unwrap_err().contains("`run`"));
        assert!(parse("run,status,done\n").unwrap_err().contains("seed"));
        assert!(parse("run,seed,status\n").unwrap_err().contains("metric"));
        let e = parse(&format!("{HEADER}a,1,1,finished\n")).unwrap_err();
        assert!(e.contains("line 2") && e.contains("fields"), "{e}");
        let e = parse(&format!("{HEADER}a,1,1,finished,,yes,36,,,,,0,\n")).unwrap_err();
        assert!(e.contains("all_done") && e.contains("yes"), "{e}");
    }

    #[test]
    fn quoted_fields_hold_commas_quotes_and_line_breaks() {
        let r = records("a,\"b,c\",\"say \"\"hi\"\"\"\r\n\"x\ny\",,\n\nlast").unwrap();
        assert_eq!(
            r,
            [
                vec!["a", "b,c", "say \"hi\""],
                vec!["x\ny", "", ""],
                vec!["last"]
            ]
        );
        assert!(records("\"open").is_err());
    }

    #[test]
    fn a_number_is_one_cell_however_it_is_written() {
        assert_eq!(super::canonical("1.0"), super::canonical("1"));
        assert_eq!(super::canonical("0.50"), "0.5");
        assert_eq!(super::canonical("builtin"), "builtin");
    }
}
