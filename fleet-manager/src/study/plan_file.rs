//! A study's runs as a plan for any scheduler: `plan.txt`, one `fleet run` command line per
//! line (absolute paths, each with its own --out: run it from any folder, in any order, as
//! often as needed), and `plan.json`, the same as argument lists with each run's settings.

use std::path::Path;

use anyhow::{anyhow, Result};
use serde_json::json;

use super::file::Study;
use super::runs::PlannedRun;

pub const PLAN_TXT: &str = "plan.txt";
pub const PLAN_JSON: &str = "plan.json";

/// A run's whole command line as words: the program, then its `fleet run` arguments.
pub fn argv(program: &Path, study: &Study, run: &PlannedRun, dir: &Path) -> Result<Vec<String>> {
    std::iter::once(program.as_os_str().to_owned())
        .chain(run.run_args(study, dir))
        .map(|w| {
            w.into_string().map_err(|w| {
                anyhow!(
                    "{}: a path that is not UTF-8 cannot go in a plan",
                    w.display()
                )
            })
        })
        .collect()
}

/// plan.txt's and plan.json's texts for the runs `fleet run` would not refuse.
pub fn render(
    program: &Path,
    study: &Study,
    plan: &[PlannedRun],
    dir: &Path,
) -> Result<(String, String)> {
    let mut text = String::new();
    let mut entries = Vec::new();
    for run in plan.iter().filter(|r| r.frozen.is_ok()) {
        let words = argv(program, study, run, dir)?;
        let line = shlex::try_join(words.iter().map(String::as_str))
            .map_err(|e| anyhow!("{}: cannot quote its command line: {e}", run.name))?;
        text += &line;
        text.push('\n');
        let settings: serde_json::Map<String, serde_json::Value> = study
            .vary
            .iter()
            .zip(&run.settings)
            .map(|((k, _), v)| (k.clone(), json!(v.to_string())))
            .collect();
        entries.push(json!({
            "run": run.relative_dir().display().to_string(),
            "cell": run.cell,
            "seed": run.seed,
            "settings": settings,
            "out": dir.join(run.relative_dir()).display().to_string(),
            "argv": words,
        }));
    }
    let json = serde_json::to_string_pretty(&json!({ "study": study.name, "runs": entries }))?;
    Ok((text, json + "\n"))
}
