//! Settings laid over a scenario from outside the file: `--set KEY=VALUE` (dotted TOML keys)
//! and a file whose `[controller]` table replaces the scenario's.

use std::path::Path;

use super::ScenarioError;

fn invalid(key: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        path: "--set".into(),
        key: key.to_owned(),
        message: message.into(),
    }
}

/// Applies one `KEY=VALUE`. VALUE is read as a TOML value (`0.8`, `[2.0, 2.0]`, `"realtime"`,
/// `true`); a bare word that is not one is taken as a string.
pub fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), ScenarioError> {
    let Some((key, value)) = set.split_once('=') else {
        return Err(invalid(
            set,
            "expected KEY=VALUE, e.g. controller.parking.k1=0.8",
        ));
    };
    let key = key.trim();
    let parts: Vec<&str> = key.split('.').collect();
    if key.is_empty() || parts.iter().any(|p| p.is_empty()) {
        return Err(invalid(
            key,
            "expected a dotted key, e.g. controller.parking.k1",
        ));
    }
    let value = value.trim();
    if out_of_range(value) {
        return Err(invalid(
            key,
            format!(
                "{value} is out of range: a number must fit a 64-bit float (at most about \
                 1.8e308) or, without a fraction or exponent, a 64-bit signed integer"
            ),
        ));
    }
    let value = parse_value(value);
    let mut here = table;
    for part in &parts[..parts.len() - 1] {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = entry
            .as_table_mut()
            .ok_or_else(|| invalid(key, format!("`{part}` is not a table")))?;
    }
    here.insert(parts[parts.len() - 1].to_owned(), value);
    Ok(())
}

/// A number TOML cannot hold (`1e309`, `99999999999999999999`), which [`parse_value`] would
/// otherwise take as the string it is.
fn out_of_range(text: &str) -> bool {
    text.chars().any(|c| c.is_ascii_digit())
        && text.parse::<f64>().is_ok()
        && format!("v = {text}").parse::<toml::Table>().is_err()
}

pub(super) fn parse_value(text: &str) -> toml::Value {
    format!("v = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_owned()))
}

/// The one rule of what a swap may change (`fleet swap --set`, an `[[events]]` swap's `set`):
/// `controller.*` settings only, the program excepted (a swap names that apart). `key` is the
/// dotted key, or a whole `KEY=VALUE`.
pub fn check_swap_setting(key: &str) -> Result<(), String> {
    let key = setting_key(key);
    if !key.starts_with("controller.") {
        return Err("only controller.* settings can change in a swap".into());
    }
    if is_program_key(key) {
        return Err(PROGRAM_NOT_A_SETTING.into());
    }
    Ok(())
}

/// Why `--set controller.command=…` is refused (in a run and in a swap alike).
pub const PROGRAM_NOT_A_SETTING: &str = "the program is not a setting: name it with \
    --controller \"CMD ARGS\" (in an [[events]] swap: `command = [...]` beside `set`)";

/// Whether a dotted key is the controller's program (`controller.command`), which `--set`
/// does not change: its paths are resolved against a folder that a setting does not have.
pub fn is_program_key(key: &str) -> bool {
    let key = setting_key(key);
    key == "controller.command" || key.starts_with("controller.command.")
}

/// The dotted key of a `KEY=VALUE` setting (or the key itself).
pub fn setting_key(set: &str) -> &str {
    set.split_once('=').map_or(set, |(k, _)| k).trim()
}

/// The `[controller]` table of a user's file (a regular file, bounded: [`super::read`]);
/// absent there, an empty table (the defaults).
pub fn read_controller_table(path: &Path) -> Result<toml::Table, ScenarioError> {
    let text = super::read::read_user_file(path)?;
    let mut other: toml::Table = toml::from_str(&text).map_err(|e| ScenarioError::Parse {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    match other.remove("controller") {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t),
        Some(_) => Err(ScenarioError::Invalid {
            path: path.display().to_string(),
            key: "controller".into(),
            message: "must be a table".into(),
        }),
    }
}

/// Replaces the scenario's `[controller]` table (an empty one: the defaults).
pub fn replace_controller(table: &mut toml::Table, controller: toml::Table) {
    table.insert("controller".into(), toml::Value::Table(controller));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_create_nested_tables_and_parse_values() {
        let mut t = toml::Table::new();
        apply_set(&mut t, "controller.parking.k1=0.8").unwrap();
        apply_set(&mut t, "controller.tracking.kp=[3.0, 3.0]").unwrap();
        apply_set(&mut t, "timing.mode=realtime").unwrap();
        assert_eq!(t["controller"]["parking"]["k1"].as_float(), Some(0.8));
        assert_eq!(
            t["controller"]["tracking"]["kp"].as_array().unwrap().len(),
            2
        );
        assert_eq!(t["timing"]["mode"].as_str(), Some("realtime"));
    }

    #[test]
    fn malformed_sets_are_refused_by_name() {
        let mut t = toml::Table::new();
        assert!(apply_set(&mut t, "controller.parking.k1")
            .unwrap_err()
            .to_string()
            .contains("KEY=VALUE"));
        assert!(apply_set(&mut t, "controller..k1=1")
            .unwrap_err()
            .to_string()
            .contains("dotted"));
        apply_set(&mut t, "a=1").unwrap();
        assert!(apply_set(&mut t, "a.b=1")
            .unwrap_err()
            .to_string()
            .contains("not a table"));
    }

    #[test]
    fn a_number_past_toml_is_out_of_range_not_a_string() {
        let mut t = toml::Table::new();
        for big in ["1e309", "-1e400", "99999999999999999999"] {
            let e = apply_set(&mut t, &format!("controller.parking.k1={big}"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("controller.parking.k1") && e.contains("out of range"),
                "{e}"
            );
        }
        // Words stay words; TOML's own inf is a float (refused later as not finite).
        apply_set(&mut t, "timing.mode=realtime").unwrap();
        apply_set(&mut t, "controller.parking.k2=inf").unwrap();
        assert_eq!(
            t["controller"]["parking"]["k2"].as_float(),
            Some(f64::INFINITY)
        );
    }
}
