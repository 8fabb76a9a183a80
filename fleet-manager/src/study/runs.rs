//! A study's runs: every cell × seed, each a `fleet run` of the scenario in lockstep with its
//! settings, in its own folder `runs/NAME` under the study's folder. What each run's frozen
//! scenario will be is known before it runs (resolved here as `fleet run` resolves it), which
//! is how a sweep run again knows which runs it may skip.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use fleet_protocol::scenario::{self, Mode, Overrides};

use super::file::Study;
use super::values::Value;

/// The folder of the run folders, under the study's.
pub const RUNS_FOLDER: &str = "runs";

/// One run of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Its folder's name under `runs/`: `cell-03-seed-2`.
    pub name: String,
    /// Its cell (0-based, in the study's order).
    pub cell: usize,
    /// The varied settings' values, in [vary]'s order.
    pub settings: Vec<Value>,
    pub seed: u64,
    /// The scenario it will run, frozen as `fleet run` writes it (`scenario.toml`); Err: why
    /// `fleet run` would refuse it (the run is recorded as failed, not run).
    pub frozen: Result<String, String>,
}

impl PlannedRun {
    /// Its folder, relative to the study's folder (as `study.csv` names it).
    pub fn relative_dir(&self) -> PathBuf {
        Path::new(RUNS_FOLDER).join(&self.name)
    }

    /// The `--set`s it runs with: the study's fixed settings, then its cell's, then its seed.
    pub fn sets(&self, study: &Study) -> Vec<String> {
        let fixed = study.set.iter().map(|(k, v)| (k, v));
        let varied = study.vary.iter().map(|(k, _)| k).zip(&self.settings);
        fixed
            .chain(varied)
            .map(|(k, v)| format!("{k}={}", v.to_toml_text()))
            .chain([format!("scenario.seed={}", self.seed)])
            .collect()
    }

    /// The arguments of its `fleet run` (after the program): the scenario, lockstep, no
    /// plots (the study draws its own), its folder (replaced if it holds an older run's
    /// results) and its settings.
    pub fn run_args(&self, study: &Study, study_dir: &Path) -> Vec<OsString> {
        let mut args: Vec<OsString> = vec!["run".into(), study.scenario.clone().into()];
        args.extend(["--mode", "lockstep", "--no-plot", "--out"].map(OsString::from));
        args.push(study_dir.join(self.relative_dir()).into());
        args.push("--overwrite".into());
        for set in self.sets(study) {
            args.push("--set".into());
            args.push(set.into());
        }
        args
    }
}

/// Every run of `study`, cell by cell and within a cell seed by seed, each resolved.
pub fn plan(study: &Study) -> Vec<PlannedRun> {
    let cells = study.cells();
    let width = (cells.max(1) - 1).to_string().len().max(2);
    let mut runs = Vec::with_capacity(cells * study.seeds.len());
    for cell in 0..cells {
        let settings: Vec<Value> = study.cell(cell).into_iter().cloned().collect();
        for &seed in &study.seeds {
            let mut run = PlannedRun {
                name: format!("cell-{cell:0width$}-seed-{seed}"),
                cell,
                settings: settings.clone(),
                seed,
                frozen: Err(String::new()),
            };
            run.frozen = frozen(study, &run);
            runs.push(run);
        }
    }
    runs
}

/// The scenario `fleet run` would freeze for `run`, or why it would refuse it (the message
/// names the scenario as the study does, not by the path it was found at, so that a study
/// collected in another folder says the same).
fn frozen(study: &Study, run: &PlannedRun) -> Result<String, String> {
    let overrides = Overrides {
        mode: Some(Mode::Lockstep),
        sets: run.sets(study),
        ..Default::default()
    };
    let mut s = scenario::load(&study.scenario, &overrides).map_err(|e| anonymous(study, e))?;
    if let Some(g) = s.groups.iter().find(|g| !g.host.is_local()) {
        // Its run would wait for a `fleet join` that no sweep starts.
        return Err(format!(
            "group {:?} is remote (host = \"remote\"): a study's runs have every group on this \
             host",
            g.name
        ));
    }
    crate::commands::run::choose_program_from(None, None, &mut s)
        .map_err(|e| anonymous(study, e))?;
    fleet_protocol::reference::check_all(&s).map_err(|e| anonymous(study, e))?;
    scenario::freeze::to_toml(&s).map_err(|e| e.to_string())
}

fn anonymous(study: &Study, e: impl std::fmt::Display) -> String {
    let text = e.to_string();
    text.replace(
        &study.scenario.display().to_string(),
        &study.scenario_as_given,
    )
}

/// Whether the run in `dir` is `run` done already: it finished (`summary.json`, ended by its
/// tasks or its duration) with the very scenario `run` would run.
pub fn already_done(run: &PlannedRun, dir: &Path) -> bool {
    ran_this(run, dir) && super::run_folder::read(dir).summary().is_some()
}

/// Whether `dir`'s `scenario.toml` is the scenario `run` would run: the same text but for the
/// comment at its head, which names the file by the path it was read from (a study moved, or
/// given by another path, or a cluster's mount, is the same study).
pub fn ran_this(run: &PlannedRun, dir: &Path) -> bool {
    let Ok(expected) = &run.frozen else {
        return false;
    };
    let frozen = scenario::read::read_bounded(
        &dir.join("scenario.toml"),
        scenario::limits::MAX_FROZEN_FILE_BYTES,
        "a frozen scenario",
    );
    frozen.is_ok_and(|t| body(&t) == body(expected))
}

/// A frozen scenario without its leading comment lines.
fn body(text: &str) -> &str {
    let mut rest = text;
    while rest.starts_with('#') {
        rest = rest.split_once('\n').map_or("", |(_, r)| r);
    }
    rest
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_body_of_a_frozen_scenario_is_what_follows_its_heading_comment() {
        assert_eq!(
            super::body("# from /a/b.toml\n# more\n[scenario]\nseed = 1\n"),
            "[scenario]\nseed = 1\n"
        );
        assert_eq!(super::body("[scenario]\n# kept\n"), "[scenario]\n# kept\n");
        assert_eq!(super::body("# only\n"), "");
    }
}
