//! A study file (`studies/*.toml`, documented in studies/README.md): the scenario, the
//! settings to vary, the seeds, the metrics, how many runs at once. Read, checked and turned
//! into a [`Study`]; every mistake is an error naming the key (exit 2).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::metrics::{self, Metric};
use super::values::{self, Value};
use crate::commands::BadInput;

/// The most runs one study may plan (cells × seeds).
pub const MAX_RUNS: usize = 100_000;
/// The largest study file read.
const MAX_FILE_BYTES: u64 = 1 << 20;

/// How the varied settings combine into cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Combine {
    /// Every combination of the values (the first key varies slowest).
    #[default]
    Grid,
    /// The i-th value of every key together (the lists must be as long).
    Zip,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    study: RawStudy,
    #[serde(default)]
    vary: toml::Table,
    #[serde(default)]
    set: toml::Table,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct RawStudy {
    name: Option<String>,
    scenario: PathBuf,
    seeds: toml::Value,
    #[serde(default)]
    combine: Combine,
    jobs: Option<i64>,
    metrics: Option<Vec<String>>,
}

/// A study, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Its name: `[study] name`, else the file's stem (the default folder is runs/NAME).
    pub name: String,
    /// The scenario file as the study names it (for messages and tables).
    pub scenario_as_given: String,
    /// The scenario file, against the study file's folder.
    pub scenario: PathBuf,
    /// The varied settings in the file's order: dotted scenario keys and their values.
    pub vary: Vec<(String, Vec<Value>)>,
    pub combine: Combine,
    /// Settings every run gets (`[set]`), in the file's order.
    pub set: Vec<(String, Value)>,
    pub seeds: Vec<u64>,
    pub metrics: Vec<Metric>,
    /// `[study] jobs`, if given.
    pub jobs: Option<usize>,
}

fn bad(path: &Path, key: &str, message: impl std::fmt::Display) -> BadInput {
    BadInput(format!("{}: {key}: {message}", path.display()))
}

/// Reads and checks the study file at `path`.
pub fn load(path: &Path) -> Result<Study, BadInput> {
    let text = fleet_protocol::scenario::read::read_bounded(path, MAX_FILE_BYTES, "a study")
        .map_err(|e| BadInput(e.to_string()))?;
    parse(&text, path)
}

/// Checks the text of a study file; `path` names it and anchors its scenario's path.
pub fn parse(text: &str, path: &Path) -> Result<Study, BadInput> {
    let raw: RawFile = toml::from_str(text)
        .map_err(|e| BadInput(format!("{}: {}", path.display(), e.message())))?;
    let s = raw.study;
    let name = match s.name {
        Some(name) => name,
        None => path
            .file_stem()
            .map(|stem| stem.to_string_lossy().into_owned())
            .unwrap_or_else(|| "study".into()),
    };
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(bad(
            path,
            "study.name",
            format!("{name:?}: use letters, digits, '-' and '_' (it names the study's folder)"),
        ));
    }
    let folder = path.parent().unwrap_or(Path::new(""));
    let flat = |table: &toml::Table, name: &str| {
        values::flatten(table)
            .map(|leaves| values::in_order(leaves, &values::file_order(text, name)))
            .map_err(|(key, e)| bad(path, &format!("{name}.{key}"), e))
    };
    let vary = flat(&raw.vary, "vary")?
        .into_iter()
        .map(|(key, v)| {
            values::expand(&v)
                .map(|list| (key.clone(), list))
                .map_err(|e| bad(path, &format!("vary.{key}"), e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let set = flat(&raw.set, "set")?
        .into_iter()
        .map(|(key, v)| {
            Value::from_toml(&v)
                .map(|value| (key.clone(), value))
                .map_err(|e| bad(path, &format!("set.{key}"), e))
        })
        .collect::<Result<Vec<_>, _>>()?;
    for (table, key) in vary
        .iter()
        .map(|(k, _)| ("vary", k))
        .chain(set.iter().map(|(k, _)| ("set", k)))
    {
        if key == "scenario.seed" {
            return Err(bad(
                path,
                &format!("{table}.{key}"),
                "the seeds are [study] seeds, not a setting",
            ));
        }
        if key == "timing.mode" {
            return Err(bad(
                path,
                &format!("{table}.{key}"),
                "a study runs every run in lockstep (fleet run --mode lockstep)",
            ));
        }
    }
    if let Some((key, _)) = set.iter().find(|(k, _)| vary.iter().any(|(v, _)| v == k)) {
        return Err(bad(
            path,
            &format!("set.{key}"),
            "is also in [vary]: a setting is either fixed or varied",
        ));
    }
    if s.combine == Combine::Zip {
        if let Some((key, list)) = vary.iter().find(|(_, l)| l.len() != vary[0].1.len()) {
            return Err(bad(
                path,
                &format!("vary.{key}"),
                format!(
                    "has {} values and vary.{} has {}: zipped lists must be as long",
                    list.len(),
                    vary[0].0,
                    vary[0].1.len()
                ),
            ));
        }
    }
    let seeds = values::seeds(&s.seeds).map_err(|e| bad(path, "study.seeds", e))?;
    let metrics = match s.metrics {
        None => Metric::ALL.to_vec(),
        Some(names) if names.is_empty() => {
            return Err(bad(
                path,
                "study.metrics",
                "is empty: leave it out for every metric",
            ))
        }
        Some(names) => names
            .iter()
            .map(|n| {
                Metric::from_name(n).ok_or_else(|| {
                    bad(
                        path,
                        "study.metrics",
                        format!("{n:?} is not a metric (one of {})", metrics::names()),
                    )
                })
            })
            .collect::<Result<Vec<_>, _>>()?,
    };
    if let Some(i) = (1..metrics.len()).find(|&i| metrics[..i].contains(&metrics[i])) {
        return Err(bad(
            path,
            "study.metrics",
            format!("names {} twice", metrics[i].name()),
        ));
    }
    let jobs = match s.jobs {
        None => None,
        Some(n) if (1..=1024).contains(&n) => Some(n as usize),
        Some(n) => {
            return Err(bad(
                path,
                "study.jobs",
                format!("must be 1 to 1024, got {n}"),
            ))
        }
    };
    let study = Study {
        name,
        scenario_as_given: s.scenario.display().to_string(),
        // Absolute: each run's `fleet run` and the plan's lines name it so, from any folder.
        scenario: std::path::absolute(folder.join(&s.scenario))
            .map_err(|e| bad(path, "study.scenario", e))?,
        vary,
        combine: s.combine,
        set,
        seeds,
        metrics,
        jobs,
    };
    let runs = study.cells().saturating_mul(study.seeds.len());
    if runs > MAX_RUNS {
        return Err(bad(
            path,
            "vary",
            format!("the study would run {runs} runs, over the limit of {MAX_RUNS}"),
        ));
    }
    Ok(study)
}

impl Study {
    /// How many cells (settings combinations) it has: 1 without [vary].
    pub fn cells(&self) -> usize {
        match self.combine {
            _ if self.vary.is_empty() => 1,
            Combine::Grid => self
                .vary
                .iter()
                .map(|(_, l)| l.len())
                .fold(1usize, usize::saturating_mul),
            Combine::Zip => self.vary[0].1.len(),
        }
    }

    /// Cell `i`'s value of each varied key, in [vary]'s order.
    pub fn cell(&self, mut i: usize) -> Vec<&Value> {
        match self.combine {
            Combine::Zip => self.vary.iter().map(|(_, l)| &l[i]).collect(),
            Combine::Grid => {
                // The last key varies fastest.
                let mut out: Vec<&Value> = self
                    .vary
                    .iter()
                    .rev()
                    .map(|(_, l)| {
                        let v = &l[i % l.len()];
                        i /= l.len();
                        v
                    })
                    .collect();
                out.reverse();
                out
            }
        }
    }
}

#[cfg(test)]
#[path = "file_tests.rs"]
mod tests;
