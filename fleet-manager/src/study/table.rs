//! A study's results from its run folders: one row per run and one aggregate per cell, as
//! `study.csv`, `cells.csv`, `timings.csv` and `study.json`. The same folders give the same
//! `study.csv` and `cells.csv` bytes wherever and however they were run: only what lockstep
//! makes deterministic goes in them, with paths relative to the study's folder; wall-clock
//! figures go to `timings.csv` and `study.json`.

use std::path::Path;

use serde_json::{json, Map, Value as Json};

use super::file::Study;
use super::run_folder::{self, RunState};
use super::runs::PlannedRun;

/// One run's row.
#[derive(Debug, Clone)]
pub struct RunRow<'a> {
    pub run: &'a PlannedRun,
    pub state: RunState,
    /// The study's metrics, in its order (None: not applicable, or the run did not finish).
    pub values: Vec<Option<f64>>,
}

/// Every planned run's row, read from its folder under `study_dir` (a run `fleet run` would
/// refuse is failed with the reason, without a folder).
pub fn rows<'a>(study: &Study, plan: &'a [PlannedRun], study_dir: &Path) -> Vec<RunRow<'a>> {
    plan.iter()
        .map(|run| {
            let state = match &run.frozen {
                Err(why) => RunState::Failed(format!("refused: {why}")),
                Ok(_) => {
                    let dir = study_dir.join(run.relative_dir());
                    match run_folder::read(&dir) {
                        // Results of an older study's run (another setting at this cell's
                        // place, an edited scenario) are not this run's.
                        RunState::Finished(_) if !super::runs::ran_this(run, &dir) => {
                            RunState::Failed(
                                "its folder holds another scenario's results (scenario.toml \
                                 differs): run the sweep to replace them"
                                    .into(),
                            )
                        }
                        state => state,
                    }
                }
            };
            let values = study
                .metrics
                .iter()
                .map(|m| state.summary().and_then(|s| m.of(s)))
                .collect();
            RunRow { run, state, values }
        })
        .collect()
}

/// The spread of one metric over a cell's finished runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub n: usize,
    pub mean: f64,
    /// The sample standard deviation (n − 1); None below 2 values.
    pub sd: Option<f64>,
    pub min: f64,
    pub max: f64,
}

impl Stats {
    /// Over `values` (in order, so the same values give the same bits); None when empty.
    pub fn of(values: &[f64]) -> Option<Self> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n > 1).then(|| {
            let square = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>();
            (square / (n - 1) as f64).sqrt()
        });
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Self {
            n,
            mean,
            sd,
            min,
            max,
        })
    }
}

/// One cell's aggregate.
#[derive(Debug, Clone)]
pub struct Cell<'a> {
    pub index: usize,
    /// Its first run (for its settings).
    pub first: &'a PlannedRun,
    pub runs: usize,
    pub finished: usize,
    /// Per metric of the study, over its finished runs.
    pub stats: Vec<Option<Stats>>,
}

/// The cells of `rows` (in order), each aggregated.
pub fn cells<'a>(study: &Study, rows: &[RunRow<'a>]) -> Vec<Cell<'a>> {
    let mut out: Vec<Cell<'a>> = Vec::new();
    for group in rows.chunk_by(|a, b| a.run.cell == b.run.cell) {
        let stats = (0..study.metrics.len())
            .map(|m| {
                let values: Vec<f64> = group.iter().filter_map(|r| r.values[m]).collect();
                Stats::of(&values)
            })
            .collect();
        out.push(Cell {
            index: group[0].run.cell,
            first: group[0].run,
            runs: group.len(),
            finished: group.iter().filter(|r| r.state.summary().is_some()).count(),
            stats,
        });
    }
    out
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_owned()
    }
}

fn line(fields: impl IntoIterator<Item = String>) -> String {
    let fields: Vec<String> = fields.into_iter().map(|f| field(&f)).collect();
    fields.join(",") + "\n"
}

fn vary_keys(study: &Study) -> impl Iterator<Item = String> + '_ {
    study.vary.iter().map(|(k, _)| k.clone())
}

/// `study.csv`: `run,<varied keys>,seed,status,why,<metrics>`.
pub fn study_csv(study: &Study, rows: &[RunRow<'_>]) -> String {
    let head = ["run".to_owned()]
        .into_iter()
        .chain(vary_keys(study))
        .chain(["seed", "status", "why"].map(String::from))
        .chain(study.metrics.iter().map(|m| m.name().to_owned()));
    let mut out = line(head);
    for r in rows {
        let why = match &r.state {
            RunState::Failed(why) => why.clone(),
            _ => String::new(),
        };
        let fields = [r.run.relative_dir().display().to_string()]
            .into_iter()
            .chain(r.run.settings.iter().map(ToString::to_string))
            .chain([r.run.seed.to_string(), r.state.status().to_owned(), why])
            .chain(
                study
                    .metrics
                    .iter()
                    .zip(&r.values)
                    .map(|(m, v)| m.format(*v)),
            );
        out += &line(fields);
    }
    out
}

fn number(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v}"))
}

/// `cells.csv`: `cell,<varied keys>,runs,finished`, then per metric `<m>_n`, `_mean`, `_sd`,
/// `_min`, `_max`.
pub fn cells_csv(study: &Study, cells: &[Cell<'_>]) -> String {
    let per_metric = study
        .metrics
        .iter()
        .flat_map(|m| ["n", "mean", "sd", "min", "max"].map(|s| format!("{}_{s}", m.name())));
    let head = ["cell".to_owned()]
        .into_iter()
        .chain(vary_keys(study))
        .chain(["runs", "finished"].map(String::from))
        .chain(per_metric);
    let mut out = line(head);
    for c in cells {
        let stats = c.stats.iter().flat_map(|s| match s {
            None => [
                "0".to_owned(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ],
            Some(s) => [
                s.n.to_string(),
                number(Some(s.mean)),
                number(s.sd),
                number(Some(s.min)),
                number(Some(s.max)),
            ],
        });
        let fields = [c.index.to_string()]
            .into_iter()
            .chain(c.first.settings.iter().map(ToString::to_string))
            .chain([c.runs.to_string(), c.finished.to_string()])
            .chain(stats);
        out += &line(fields);
    }
    out
}

/// `timings.csv`: `run,status,wall_time_s,realtime_factor` (the sim loop's, from each
/// summary: these differ from machine to machine and run to run).
pub fn timings_csv(rows: &[RunRow<'_>]) -> String {
    let mut out = line(["run", "status", "wall_time_s", "realtime_factor"].map(String::from));
    for r in rows {
        let s = r.state.summary();
        out += &line([
            r.run.relative_dir().display().to_string(),
            r.state.status().to_owned(),
            number(s.map(|s| s.wall_time_s)),
            number(s.map(|s| s.realtime_factor)),
        ]);
    }
    out
}

fn json_number(v: Option<f64>) -> Json {
    v.and_then(serde_json::Number::from_f64)
        .map_or(Json::Null, Json::Number)
}

/// `study.json`: the study, each run (its settings, seed, status, metrics and timings) and
/// each cell's aggregate, and `sweep`: what the sweep itself measured (`null` for
/// `--collect`).
pub fn study_json(study: &Study, rows: &[RunRow<'_>], cells: &[Cell<'_>], sweep: Json) -> String {
    let settings = |run: &PlannedRun| -> Map<String, Json> {
        vary_keys(study)
            .zip(&run.settings)
            .map(|(k, v)| (k, toml_to_json(v)))
            .collect()
    };
    let metrics = |values: &[Option<f64>]| -> Map<String, Json> {
        study
            .metrics
            .iter()
            .zip(values)
            .map(|(m, v)| (m.name().to_owned(), json_number(*v)))
            .collect()
    };
    let runs: Vec<Json> = rows
        .iter()
        .map(|r| {
            let s = r.state.summary();
            json!({
                "run": r.run.relative_dir().display().to_string(),
                "cell": r.run.cell,
                "settings": settings(r.run),
                "seed": r.run.seed,
                "status": r.state.status(),
                "why": match &r.state { RunState::Failed(w) => Json::from(w.as_str()), _ => Json::Null },
                "metrics": metrics(&r.values),
                "wall_time_s": json_number(s.map(|s| s.wall_time_s)),
                "realtime_factor": json_number(s.map(|s| s.realtime_factor)),
            })
        })
        .collect();
    let cells: Vec<Json> = cells
        .iter()
        .map(|c| {
            let stats: Map<String, Json> = study
                .metrics
                .iter()
                .zip(&c.stats)
                .map(|(m, s)| {
                    let v = match s {
                        None => json!({ "n": 0 }),
                        Some(s) => json!({
                            "n": s.n, "mean": json_number(Some(s.mean)), "sd": json_number(s.sd),
                            "min": json_number(Some(s.min)), "max": json_number(Some(s.max)),
                        }),
                    };
                    (m.name().to_owned(), v)
                })
                .collect();
            json!({
                "cell": c.index, "settings": settings(c.first), "runs": c.runs,
                "finished": c.finished, "metrics": stats,
            })
        })
        .collect();
    let doc = json!({
        "study": study.name,
        "scenario": study.scenario_as_given,
        "combine": format!("{:?}", study.combine).to_lowercase(),
        "vary": study.vary.iter().map(|(k, l)| json!({ "key": k, "values": l.iter().map(toml_to_json).collect::<Vec<_>>() })).collect::<Vec<_>>(),
        "set": study.set.iter().map(|(k, v)| (k.clone(), toml_to_json(v))).collect::<Map<_, _>>(),
        "seeds": study.seeds,
        "metrics": study.metrics.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "runs": runs,
        "cells": cells,
        "sweep": sweep,
    });
    serde_json::to_string_pretty(&doc).expect("a study is JSON") + "\n"
}

fn toml_to_json(v: &super::values::Value) -> Json {
    use super::values::Value;
    match v {
        Value::Float(x) => json_number(Some(*x)),
        Value::Int(n) => Json::from(*n),
        Value::Bool(b) => Json::from(*b),
        Value::Text(s) => Json::from(s.as_str()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_are_the_sample_spread_and_none_of_nothing() {
        let s = Stats::of(&[2.0, 4.0, 9.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max), (3, 5.0, 2.0, 9.0));
        assert_eq!(s.sd, Some(((9.0 + 1.0 + 16.0) / 2.0f64).sqrt()));
        assert_eq!(
            Stats::of(&[7.0]).unwrap().sd,
            None,
            "one value has no spread"
        );
        assert_eq!(Stats::of(&[]), None);
    }

    #[test]
    fn a_field_with_a_comma_or_a_quote_is_quoted() {
        assert_eq!(field("plain"), "plain");
        assert_eq!(field("a, b"), "\"a, b\"");
        assert_eq!(field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(line(["a".into(), "b,c".into()]), "a,\"b,c\"\n");
    }
}
