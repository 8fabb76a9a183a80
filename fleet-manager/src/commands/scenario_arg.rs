//! The scenario of `fleet run`: the file the user names, or with none the demo —
//! `./configs/demo.toml` if it is there (a checkout), else the copy built into the binary, so
//! that an installed `fleet` runs from any directory.

use std::path::{Path, PathBuf};

use fleet_protocol::scenario::{self, Overrides, ResolvedScenario, ScenarioError};

/// `configs/demo.toml`, as it was when this binary was built.
pub const BUILT_IN_DEMO: &str = include_str!("../../../configs/demo.toml");

/// Where the demo is looked for first, relative to the working directory.
pub const DEMO_FILE: &str = "configs/demo.toml";

/// `configs/stress.toml`, as it was when this binary was built (`fleet stress`'s default).
pub const BUILT_IN_STRESS: &str = include_str!("../../../configs/stress.toml");

/// Where `fleet stress` looks for its default scenario first.
pub const STRESS_FILE: &str = "configs/stress.toml";

/// The resolved scenario and how to name where it came from.
pub struct Chosen {
    pub scenario: ResolvedScenario,
    /// The file, or "the built-in demo".
    pub from: String,
    /// Whether the user named no scenario (so the demo was chosen).
    pub defaulted: bool,
}

/// Resolves `given` (a user's file: regular, bounded, never blocking), or the demo.
pub fn choose(given: Option<&Path>, overrides: &Overrides) -> Result<Chosen, ScenarioError> {
    if let Some(path) = given {
        return Ok(Chosen {
            scenario: scenario::load(path, overrides)?,
            from: path.display().to_string(),
            defaulted: false,
        });
    }
    let file = Path::new(DEMO_FILE);
    if file.is_file() {
        return Ok(Chosen {
            scenario: scenario::load(file, overrides)?,
            from: DEMO_FILE.to_owned(),
            defaulted: true,
        });
    }
    let from = "the built-in demo".to_owned();
    let mut s = scenario::parse(BUILT_IN_DEMO, &from, "demo", overrides)?;
    s.source = Some(PathBuf::from("(the demo built into fleet)"));
    Ok(Chosen {
        scenario: s,
        from,
        defaulted: true,
    })
}

/// `fleet stress`'s scenario file: the one given, else ./configs/stress.toml, else the built-in
/// copy written to `folder` (each size is a `fleet run` of a file). `folder` must exist.
pub fn stress_file(given: Option<&Path>, folder: &Path) -> std::io::Result<PathBuf> {
    if let Some(path) = given {
        return Ok(path.to_owned());
    }
    if Path::new(STRESS_FILE).is_file() {
        return Ok(PathBuf::from(STRESS_FILE));
    }
    let path = folder.join("stress-scenario.toml");
    std::io::Write::write_all(
        &mut fleet_protocol::results_file::create_result_file(&path)?,
        BUILT_IN_STRESS.as_bytes(),
    )?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_stress_scenario_resolves() {
        let s = scenario::parse(BUILT_IN_STRESS, "stress", "stress", &Overrides::default());
        assert!(s.unwrap().robots.len() > 1);
    }

    #[test]
    fn the_built_in_demo_resolves_and_is_the_shipped_one() {
        let s = scenario::parse(BUILT_IN_DEMO, "demo", "demo", &Overrides::default()).unwrap();
        assert_eq!(s.name, "demo");
        assert!(s.robots.len() > 1);
    }
}
