//! Holds configs/README.md to the structs: every key of every section is documented in its
//! section's table, and every documented key exists. A key added to a struct without its row
//! (or a row left behind by a removed key) fails here, naming it.

use std::collections::{BTreeMap, BTreeSet};

use super::keys::field_names;
use super::*;
use crate::scenario::raw::{
    ControllerSection, FleetSection, RawEvent, RawGroup, RawScenario, RobotEntry, RobotSection,
};

/// Built in, so that an edit of the README rebuilds the test (and nothing reads a file).
const README: &str = include_str!("../../../../configs/README.md");

/// Every table of the schema and its keys: the top level (`""`) and each section by its dotted
/// name. A key of a table that is a table itself (`controller.parking`) is documented by that
/// table's own section in the README.
fn schema() -> BTreeMap<&'static str, &'static [&'static str]> {
    BTreeMap::from([
        ("", field_names::<RawScenario>()),
        ("scenario", field_names::<ScenarioSection>()),
        ("timing", field_names::<TimingSection>()),
        ("world", field_names::<WorldSection>()),
        ("robot", field_names::<RobotSection>()),
        ("controller", field_names::<ControllerSection>()),
        ("controller.parking", field_names::<ParkingSection>()),
        ("controller.tracking", field_names::<TrackingSection>()),
        (
            "controller.pure-pursuit",
            field_names::<PurePursuitSection>(),
        ),
        ("controller.avoidance", field_names::<AvoidanceSection>()),
        ("robots", field_names::<RobotEntry>()),
        ("fleet", field_names::<FleetSection>()),
        ("supervision", field_names::<SupervisionSection>()),
        ("noise", field_names::<NoiseSection>()),
        ("sensors", field_names::<SensorsSection>()),
        ("sensors.lidar", field_names::<LidarSection>()),
        ("sensors.neighbours", field_names::<NeighboursSection>()),
        ("sensors.contact", field_names::<ContactSection>()),
        ("controllers", field_names::<RawGroup>()),
        ("events", field_names::<RawEvent>()),
    ])
}

/// The README's sections (`## `[timing]``, `## `[[robots]]` — …`) and the keys of each one's
/// key table (the first column's backticked words; "any `[robot]` key" names a whole
/// section's).
fn documented(readme: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut sections: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut current: Option<String> = None;
    let mut in_key_table = false;
    for line in readme.lines() {
        if line.starts_with("## ") || line.starts_with("### ") {
            current = heading_table(line);
            if let Some(name) = &current {
                sections.entry(name.clone()).or_default();
            }
            in_key_table = false;
        } else if line.starts_with("| key |") {
            in_key_table = current.is_some();
        } else if !line.starts_with('|') {
            in_key_table = false;
        } else if in_key_table && !line.starts_with("|---") {
            let first = line.split('|').nth(1).unwrap_or("");
            let keys = sections.get_mut(current.as_deref().unwrap()).unwrap();
            keys.extend(backticked(first).map(str::to_owned));
        }
    }
    sections
}

/// The table a `## ` heading documents: its first backticked `[name]` or `[[name]]`.
fn heading_table(line: &str) -> Option<String> {
    let word = backticked(line).next()?;
    let name = whole_section(word);
    (word.starts_with('[') && !name.is_empty()).then(|| name.to_owned())
}

/// `robot` of `[robot]`.
fn whole_section(key: &str) -> &str {
    key.trim_start_matches('[').trim_end_matches(']')
}

fn backticked(text: &str) -> impl Iterator<Item = &str> {
    text.split('`').skip(1).step_by(2)
}

#[test]
fn every_key_is_documented_and_every_documented_key_exists() {
    let docs = documented(README);
    let schema = schema();
    let mut problems = Vec::new();
    for (table, keys) in &schema {
        let shown = if table.is_empty() {
            "the top level"
        } else {
            table
        };
        if !table.is_empty() && !docs.contains_key(*table) {
            problems.push(format!("[{table}] has no section in configs/README.md"));
        }
        let written = docs.get(*table).cloned().unwrap_or_default();
        let expanded: BTreeSet<&str> = written
            .iter()
            .flat_map(|key| match schema.get(whole_section(key)) {
                Some(theirs) if key.starts_with('[') => theirs.to_vec(),
                _ => vec![key.as_str()],
            })
            .collect();
        for key in *keys {
            let sub = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            if !expanded.contains(key) && !docs.contains_key(&sub) {
                problems.push(format!("`{key}` of {shown} is not documented"));
            }
        }
        for key in &written {
            // "any `[robot]` key": the whole section's keys.
            let section = key.starts_with('[') && schema.contains_key(whole_section(key));
            if !keys.contains(&key.as_str()) && !section {
                problems.push(format!(
                    "configs/README.md documents `{key}` in [{table}]: no such key"
                ));
            }
        }
    }
    for table in docs.keys() {
        if !schema.contains_key(table.as_str()) {
            problems.push(format!(
                "configs/README.md has a section [{table}] the schema lacks"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_readme_parser_reads_keys_and_sections() {
    let text = "## `[timing]`\n\n| key | default | meaning |\n|---|---|---|\n\
                | `k1`, `k2` | `0.5` | gains |\n| any `[robot]` key | x |\n\ntext `[not]`\n\
                ## Limits\n| key | x |\n| `stray` | y |\n";
    let docs = documented(text);
    assert_eq!(docs.len(), 1, "{docs:?}");
    let keys: Vec<&str> = docs["timing"].iter().map(String::as_str).collect();
    assert_eq!(keys, ["[robot]", "k1", "k2"]);
}
