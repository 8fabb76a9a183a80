//! `fleet compare`'s table: the metrics of several runs side by side, and each run's
//! difference from the first (B − A), with whether it is the better or the worse
//! (`Metric::lower_is_better`). Written for the terminal (`text`, missing values as "—") and
//! as `compare.csv` (`csv`, missing values empty, numbers in `Metric::format`'s exact form).

use super::metrics::Metric;

/// One run's column (or one study cell's): its short name and the value of every metric
/// (`Metric::ALL`'s order).
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub values: [Option<f64>; Metric::ALL.len()],
    pub kind: Kind,
}

/// What a column's values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// One run's metrics, written as `Metric::format` writes them.
    Run,
    /// Means over runs: every value in its shortest exact form (a mean of counts has a
    /// fraction; all_done's mean is the fraction of runs with every robot done).
    Mean,
}

impl Column {
    pub fn of(name: impl Into<String>, summary: &fleet_protocol::results::Summary) -> Self {
        Self {
            name: name.into(),
            values: Metric::ALL.map(|m| m.of(summary)),
            kind: Kind::Run,
        }
    }

    /// A column of means (a study's cell).
    pub fn means(name: impl Into<String>, values: [Option<f64>; Metric::ALL.len()]) -> Self {
        Self {
            name: name.into(),
            values,
            kind: Kind::Mean,
        }
    }
}

/// A value as a column of `kind` writes it; empty when missing.
pub fn written(m: Metric, kind: Kind, value: Option<f64>) -> String {
    match (kind, value) {
        (Kind::Run, v) => m.format(v),
        (Kind::Mean, None) => String::new(),
        (Kind::Mean, Some(v)) => format!("{v}"),
    }
}

/// How a run's value stands against the first run's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Better,
    Worse,
    Same,
}

impl Verdict {
    pub fn word(self) -> &'static str {
        match self {
            Self::Better => "better",
            Self::Worse => "worse",
            Self::Same => "same",
        }
    }
}

/// `b − a` of metric `m`, written to the precision of the two values as `Metric::format`
/// writes them (27.2 and 25.1 differ by "-2.1", not "-2.0999999999999979"); whole metrics
/// (all_done as 1/0) as whole numbers. None when either value is missing.
pub fn difference(m: Metric, a: Option<f64>, b: Option<f64>) -> Option<String> {
    difference_in(m, Kind::Run, a, b)
}

/// [`difference`] of two values of columns of `kind` (means: to their written precision).
pub fn difference_in(m: Metric, kind: Kind, a: Option<f64>, b: Option<f64>) -> Option<String> {
    let (a, b) = (a?, b?);
    let places = if m.is_whole() && kind == Kind::Run {
        0
    } else {
        decimals(&written(m, kind, Some(a))).max(decimals(&written(m, kind, Some(b))))
    };
    let text = format!("{:.places$}", b - a);
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        &text
    };
    // "-0" and "-0.000" are zero.
    Some(if text.parse::<f64>() == Ok(0.0) {
        "0".to_owned()
    } else {
        text.to_owned()
    })
}

/// Whether `b` is better than `a` for metric `m` (the difference as `difference` writes it:
/// what the table says is zero is the same).
pub fn verdict(m: Metric, a: Option<f64>, b: Option<f64>) -> Option<Verdict> {
    verdict_in(m, Kind::Run, a, b)
}

/// [`verdict`] of two values of columns of `kind`.
pub fn verdict_in(m: Metric, kind: Kind, a: Option<f64>, b: Option<f64>) -> Option<Verdict> {
    let d: f64 = difference_in(m, kind, a, b)?.parse().ok()?;
    Some(if d == 0.0 {
        Verdict::Same
    } else if (d < 0.0) == m.lower_is_better() {
        Verdict::Better
    } else {
        Verdict::Worse
    })
}

/// The digits after the point in `text` (Rust writes f64 without an exponent).
fn decimals(text: &str) -> usize {
    text.split_once('.').map_or(0, |(_, f)| f.len())
}

/// The terminal's table: a row per metric, a column per run, and a column per run after the
/// first with its difference from the first ("+2 worse", "-2.1 better", "0 same"). Columns
/// padded to their widest cell; a missing value is "—".
pub fn text(columns: &[Column]) -> String {
    let Some(first) = columns.first() else {
        return String::new();
    };
    let mut rows: Vec<Vec<String>> = Vec::with_capacity(Metric::ALL.len() + 1);
    let mut header = vec!["metric".to_owned()];
    header.extend(columns.iter().map(|c| c.name.clone()));
    header.extend(
        columns[1..]
            .iter()
            .map(|c| format!("{} − {}", c.name, first.name)),
    );
    rows.push(header);
    for (k, m) in Metric::ALL.into_iter().enumerate() {
        let mut row = vec![m.name().to_owned()];
        row.extend(columns.iter().map(|c| match c.values[k] {
            None => "—".to_owned(),
            v => written(m, c.kind, v),
        }));
        row.extend(columns[1..].iter().map(|c| {
            let (a, b) = (first.values[k], c.values[k]);
            let kind = pair_kind(first, c);
            let sign = |d: &str| {
                if d.starts_with('-') || d == "0" {
                    ""
                } else {
                    "+"
                }
            };
            match (difference_in(m, kind, a, b), judged(first, c, k, kind)) {
                (Some(d), Some(v)) => format!("{}{d} {}", sign(&d), v.word()),
                (Some(d), None) => format!("{}{d} (done differs)", sign(&d)),
                _ => "—".to_owned(),
            }
        }));
        rows.push(row);
    }
    let widths: Vec<usize> = (0..rows[0].len())
        .map(|i| rows.iter().map(|r| r[i].chars().count()).max().unwrap_or(0))
        .collect();
    let mut out = String::new();
    for row in rows {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .map(|(cell, &w)| format!("{cell}{}", " ".repeat(w - cell.chars().count())))
            .collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// `compare.csv`: `metric`, a column per run (named by its short name), then for each run
/// after the first "<B> - <A>" (the difference) and "<B> vs <A>" (better, worse or same); a
/// row per metric in `Metric::ALL`'s order. Missing values are empty; the same runs give the
/// same bytes.
pub fn csv(columns: &[Column]) -> String {
    if columns.is_empty() {
        return String::new();
    }
    let mut out = line(&csv_header(columns));
    for row in csv_rows(columns) {
        out.push_str(&line(&row));
    }
    out
}

/// `csv`'s header: `metric`, the columns' names, and per column after the first
/// "<B> - <A>" and "<B> vs <A>".
pub fn csv_header(columns: &[Column]) -> Vec<String> {
    let mut header = vec!["metric".to_owned()];
    header.extend(columns.iter().map(|c| c.name.clone()));
    if let Some(first) = columns.first() {
        for c in &columns[1..] {
            header.push(format!("{} - {}", c.name, first.name));
            header.push(format!("{} vs {}", c.name, first.name));
        }
    }
    header
}

/// `csv`'s rows without its header: per metric, its name, each column's value, and per
/// column after the first its difference and verdict.
pub fn csv_rows(columns: &[Column]) -> Vec<Vec<String>> {
    let Some(first) = columns.first() else {
        return Vec::new();
    };
    let mut rows = Vec::with_capacity(Metric::ALL.len());
    for (k, m) in Metric::ALL.into_iter().enumerate() {
        let mut row = vec![m.name().to_owned()];
        row.extend(columns.iter().map(|c| written(m, c.kind, c.values[k])));
        for c in &columns[1..] {
            let (a, b) = (first.values[k], c.values[k]);
            let kind = pair_kind(first, c);
            row.push(difference_in(m, kind, a, b).unwrap_or_default());
            let v = judged(first, c, k, kind);
            row.push(v.map(|v| v.word().to_owned()).unwrap_or_default());
        }
        rows.push(row);
    }
    rows
}

/// The verdict on metric `k` of `c` against `first`; none for a makespan when the two did
/// not finish as many robots (one robot parked early is not a better run than all parked
/// later).
fn judged(first: &Column, c: &Column, k: usize, kind: Kind) -> Option<Verdict> {
    let m = Metric::ALL[k];
    let done = Metric::ALL.iter().position(|x| *x == Metric::Done)?;
    if m == Metric::Makespan && first.values[done] != c.values[done] {
        return None;
    }
    verdict_in(m, kind, first.values[k], c.values[k])
}

/// Two runs' values differ as runs'; anything with a mean, as means.
fn pair_kind(a: &Column, b: &Column) -> Kind {
    if a.kind == Kind::Run && b.kind == Kind::Run {
        Kind::Run
    } else {
        Kind::Mean
    }
}

/// A CSV line: fields with a comma, a quote or a line break quoted (RFC 4180).
pub fn line(fields: &[String]) -> String {
    let quoted: Vec<String> = fields
        .iter()
        .map(|f| {
            if f.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", f.replace('"', "\"\""))
            } else {
                f.clone()
            }
        })
        .collect();
    format!("{}\n", quoted.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(name: &str, values: [Option<f64>; 8]) -> Column {
        Column {
            name: name.into(),
            values,
            kind: Kind::Run,
        }
    }

    /// all_done, done, makespan, mean error, max error, tracking RMS, collisions, clearance.
    fn pair() -> Vec<Column> {
        vec![
            column(
                "base",
                [
                    Some(1.0),
                    Some(36.0),
                    Some(27.2),
                    Some(0.02),
                    Some(0.049),
                    None,
                    Some(0.0),
                    Some(0.31),
                ],
            ),
            column(
                "k1",
                [
                    Some(0.0),
                    Some(35.0),
                    Some(25.1),
                    Some(0.02),
                    Some(0.0512),
                    None,
                    Some(2.0),
                    None,
                ],
            ),
        ]
    }

    #[test]
    fn differences_are_written_to_the_values_precision() {
        assert_eq!(
            difference(Metric::Makespan, Some(27.2), Some(25.1)).as_deref(),
            Some("-2.1")
        );
        assert_eq!(
            difference(Metric::PositionErrorMax, Some(0.049), Some(0.0512)).as_deref(),
            Some("0.0022")
        );
        assert_eq!(
            difference(Metric::Collisions, Some(0.0), Some(2.0)).as_deref(),
            Some("2")
        );
        assert_eq!(
            difference(Metric::AllDone, Some(1.0), Some(0.0)).as_deref(),
            Some("-1")
        );
        assert_eq!(
            difference(Metric::Makespan, Some(3.5), Some(3.5)).as_deref(),
            Some("0")
        );
        // 0.3 − 0.1 is 0.19999999999999998 in f64; the table says 0.2.
        assert_eq!(
            difference(Metric::MinClearance, Some(0.1), Some(0.3)).as_deref(),
            Some("0.2")
        );
        assert_eq!(difference(Metric::TrackingRms, None, Some(0.1)), None);
        assert_eq!(difference(Metric::TrackingRms, Some(0.1), None), None);
    }

    #[test]
    fn means_keep_their_fractions_and_differ_to_their_precision() {
        let mut values = [None; 8];
        values[0] = Some(2.0 / 3.0);
        values[1] = Some(35.5);
        values[6] = Some(0.5);
        let a = Column::means("a", values);
        values[0] = Some(1.0);
        values[1] = Some(36.0);
        let rows = csv_rows(&[a, Column::means("b", values)]);
        let expect = [
            "all_done",
            "0.6666666666666666",
            "1",
            "0.3333333333333334",
            "better",
        ];
        assert_eq!(rows[0], expect);
        assert_eq!(rows[1], ["done", "35.5", "36", "0.5", "better"]);
        assert_eq!(rows[2], ["makespan_s", "", "", "", ""]);
        assert_eq!(rows[6], ["collisions", "0.5", "0.5", "0", "same"]);
    }

    #[test]
    fn better_follows_the_metrics_direction() {
        use Verdict::*;
        let v = |m, a: f64, b: f64| verdict(m, Some(a), Some(b));
        assert_eq!(v(Metric::Makespan, 27.2, 25.1), Some(Better));
        assert_eq!(v(Metric::Collisions, 0.0, 2.0), Some(Worse));
        assert_eq!(v(Metric::Done, 36.0, 35.0), Some(Worse));
        assert_eq!(v(Metric::AllDone, 0.0, 1.0), Some(Better));
        assert_eq!(v(Metric::MinClearance, 0.3, 0.5), Some(Better));
        assert_eq!(v(Metric::PositionErrorMean, 0.02, 0.02), Some(Same));
        assert_eq!(verdict(Metric::MinClearance, Some(0.3), None), None);
    }

    #[test]
    fn a_makespan_is_judged_only_between_runs_that_finished_as_many_robots() {
        let run = |done: f64, makespan: f64| {
            let mut values = [None; Metric::ALL.len()];
            values[1] = Some(done);
            values[2] = Some(makespan);
            column("r", values)
        };
        let k = 2;
        assert_eq!(Metric::ALL[k], Metric::Makespan);
        assert_eq!(judged(&run(36.0, 30.0), &run(1.0, 2.0), k, Kind::Run), None);
        assert_eq!(
            judged(&run(36.0, 30.0), &run(36.0, 25.0), k, Kind::Run),
            Some(Verdict::Better)
        );
    }

    #[test]
    fn the_terminal_table_has_a_row_per_metric_and_dashes_for_missing_values() {
        let t = text(&pair());
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 1 + Metric::ALL.len(), "{t}");
        let cells = |l: &str| l.split_whitespace().map(str::to_owned).collect::<Vec<_>>();
        assert_eq!(cells(lines[0]), ["metric", "base", "k1", "k1", "−", "base"]);
        assert_eq!(
            cells(lines[1]),
            ["all_done", "true", "false", "-1", "worse"]
        );
        // k1 finished 35 robots, base 36: its earlier makespan is no verdict.
        assert_eq!(
            cells(lines[3]),
            ["makespan_s", "27.2", "25.1", "-2.1", "(done", "differs)"]
        );
        assert_eq!(cells(lines[4])[3..], ["0", "same"]);
        assert_eq!(cells(lines[6]), ["tracking_rms_m", "—", "—", "—"]);
        assert_eq!(cells(lines[7]), ["collisions", "0", "2", "+2", "worse"]);
        assert_eq!(cells(lines[8]), ["min_clearance_m", "0.31", "—", "—"]);
        // Aligned: every value of a column starts where its header does.
        let at = lines[0].find("k1").unwrap();
        assert_eq!(&lines[3][at..at + 4], "25.1");
    }

    #[test]
    fn the_csv_has_exact_values_empty_cells_and_a_difference_per_later_run() {
        let mut columns = pair();
        columns.push(column("c,3", [Some(1.0); 8]));
        let csv = csv(&columns);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "metric,base,k1,\"c,3\",k1 - base,k1 vs base,\"c,3 - base\",\"c,3 vs base\""
        );
        assert_eq!(lines[3], "makespan_s,27.2,25.1,1,-2.1,,-26.2,");
        assert_eq!(lines[6], "tracking_rms_m,,,1,,,,");
        assert_eq!(lines[8], "min_clearance_m,0.31,,1,,,0.69,better");
        assert_eq!(lines.len(), 1 + Metric::ALL.len());
        assert!(csv.ends_with('\n'));
    }
}
