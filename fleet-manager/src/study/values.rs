//! The values a study gives its settings and seeds: lists and ranges, read from TOML.

use std::fmt;

/// The most values one range may give.
const MAX_RANGE_VALUES: usize = 10_000;

/// One setting's value, as `--set KEY=VALUE` passes it on.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Float(f64),
    Int(i64),
    Bool(bool),
    Text(String),
}

impl Value {
    pub fn from_toml(v: &toml::Value) -> Result<Self, String> {
        Ok(match v {
            toml::Value::Float(x) if x.is_finite() => Self::Float(*x),
            toml::Value::Float(x) => return Err(format!("{x} is not a finite number")),
            toml::Value::Integer(n) => Self::Int(*n),
            toml::Value::Boolean(b) => Self::Bool(*b),
            toml::Value::String(s) if s.chars().any(char::is_control) => {
                return Err(format!(
                    "{s:?} holds a control character (a line break, a tab): a setting goes on a \
                     command line, one line per run"
                ))
            }
            toml::Value::String(s) => Self::Text(s.clone()),
            other => {
                return Err(format!(
                    "{other} is a {}: give a number, a boolean or a string",
                    other.type_str()
                ))
            }
        })
    }

    /// The value as TOML writes it, for `--set KEY=VALUE` (a string quoted).
    pub fn to_toml_text(&self) -> String {
        match self {
            Self::Float(x) => toml::Value::Float(*x).to_string(),
            Self::Int(n) => n.to_string(),
            Self::Bool(b) => b.to_string(),
            Self::Text(s) => toml::Value::String(s.clone()).to_string(),
        }
    }

    /// A number, for a picture's axis.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Float(x) => Some(*x),
            Self::Int(n) => Some(*n as f64),
            _ => None,
        }
    }
}

/// As a table's cell shows it: numbers as TOML writes them (`1.0`, `2`), a string bare.
impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Text(s) => f.write_str(s),
            other => f.write_str(&other.to_toml_text()),
        }
    }
}

/// The leaves of a table as dotted keys, in the file's order: `[vary.controller.parking]
/// k1 = …` and `"controller.parking.k1" = …` both give `controller.parking.k1`. A table is a
/// leaf when it is a range (`{ from, to, … }`).
pub fn flatten(table: &toml::Table) -> Result<Vec<(String, toml::Value)>, (String, String)> {
    let mut out = Vec::new();
    for (key, value) in table {
        match value {
            toml::Value::Table(inner) if !is_range(inner) => {
                if inner.is_empty() {
                    return Err((key.clone(), "is an empty table".into()));
                }
                for (sub, v) in flatten(inner).map_err(|(k, e)| (format!("{key}.{k}"), e))? {
                    out.push((format!("{key}.{sub}"), v));
                }
            }
            v => out.push((key.clone(), v.clone())),
        }
    }
    Ok(out)
}

fn is_range(t: &toml::Table) -> bool {
    t.contains_key("from") || t.contains_key("to")
}

/// A varied setting's values: a list (`[0.5, 1.0]`), or a range `{ from, to, count }` (count
/// values evenly from `from` to `to`, both included) or `{ from, to, step }` (from `from` by
/// `step` while not past `to`).
pub fn expand(v: &toml::Value) -> Result<Vec<Value>, String> {
    let list = match v {
        toml::Value::Array(items) => items
            .iter()
            .map(Value::from_toml)
            .collect::<Result<Vec<_>, _>>()?,
        toml::Value::Table(t) => range(t)?,
        other => {
            return Err(format!(
                "{other} is one value: give a list ([a, b, …]) or a range ({{ from = a, to = b, \
                 count = n }} or {{ from = a, to = b, step = s }})"
            ))
        }
    };
    if list.is_empty() {
        return Err("has no values".into());
    }
    if let Some(i) = (1..list.len()).find(|&i| list[..i].contains(&list[i])) {
        return Err(format!("gives {} twice", list[i]));
    }
    Ok(list)
}

fn range(t: &toml::Table) -> Result<Vec<Value>, String> {
    if let Some(k) = t
        .keys()
        .find(|k| !["from", "to", "count", "step"].contains(&k.as_str()))
    {
        return Err(format!(
            "`{k}` is not a key of a range (from, to, and count or step)"
        ));
    }
    let number = |k: &str| -> Result<f64, String> {
        let v = t.get(k).ok_or_else(|| format!("a range needs `{k}`"))?;
        v.as_float()
            .or_else(|| v.as_integer().map(|n| n as f64))
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{k}` must be a finite number, got {v}"))
    };
    let (from, to) = (number("from")?, number("to")?);
    let ints = ["from", "to", "step"]
        .iter()
        .all(|k| t.get(*k).is_none_or(toml::Value::is_integer))
        && t.contains_key("step");
    let values: Vec<f64> = match (t.get("count"), t.get("step")) {
        (Some(_), Some(_)) => return Err("give `count` or `step`, not both".into()),
        (None, None) => return Err("a range needs `count` or `step`".into()),
        (Some(c), None) => {
            let count = c
                .as_integer()
                .filter(|n| (1..=MAX_RANGE_VALUES as i64).contains(n))
                .ok_or_else(|| format!("`count` must be 1 to {MAX_RANGE_VALUES}, got {c}"))?;
            if count == 1 && from != to {
                return Err("`count` 1 needs `from` = `to`".into());
            }
            let n = count as usize;
            (0..n)
                .map(|i| match i {
                    0 => from,
                    i if i == n - 1 => to,
                    i => tidy(from + (to - from) * i as f64 / (n - 1) as f64),
                })
                .collect()
        }
        (None, Some(_)) => {
            let step = number("step")?;
            if step == 0.0 || (to - from) * step < 0.0 {
                return Err(format!(
                    "`step` {step} never gets from {from} to {to}: give it the sign of to − from \
                     and not 0"
                ));
            }
            let n = ((to - from) / step + 1e-9).floor() as usize + 1;
            if n > MAX_RANGE_VALUES {
                return Err(format!(
                    "gives {n} values, over the limit of {MAX_RANGE_VALUES}"
                ));
            }
            (0..n).map(|i| tidy(from + step * i as f64)).collect()
        }
    };
    Ok(values
        .into_iter()
        .map(|x| {
            if ints {
                Value::Int(x as i64)
            } else {
                Value::Float(x)
            }
        })
        .collect())
}

/// `x` to 12 decimals, so that 0.1 × 3 reads 0.3 and not 0.30000000000000004.
fn tidy(x: f64) -> f64 {
    format!("{x:.12}").parse().unwrap_or(x)
}

/// `[study] seeds`: a list of seeds (`[1, 2, 3]`) or `{ from = 1, count = 10 }`.
pub fn seeds(v: &toml::Value) -> Result<Vec<u64>, String> {
    let list: Vec<i64> = match v {
        toml::Value::Array(items) => items
            .iter()
            .map(|s| {
                s.as_integer()
                    .ok_or_else(|| format!("{s} is not a whole number"))
            })
            .collect::<Result<_, _>>()?,
        toml::Value::Table(t) => {
            if let Some(k) = t.keys().find(|k| !["from", "count"].contains(&k.as_str())) {
                return Err(format!("`{k}` is not a key of seeds (from, count)"));
            }
            let get = |k: &str| {
                t.get(k)
                    .and_then(toml::Value::as_integer)
                    .ok_or_else(|| format!("seeds need a whole number `{k}`"))
            };
            let (from, count) = (get("from")?, get("count")?);
            if !(1..=MAX_RANGE_VALUES as i64).contains(&count) {
                return Err(format!(
                    "`count` must be 1 to {MAX_RANGE_VALUES}, got {count}"
                ));
            }
            let last = from
                .checked_add(count - 1)
                .ok_or("the seeds pass the largest seed")?;
            (from..=last).collect()
        }
        other => {
            return Err(format!(
                "{other}: give a list of seeds or {{ from, count }}"
            ))
        }
    };
    if list.is_empty() {
        return Err("is empty: give at least one seed".into());
    }
    if let Some(s) = list.iter().find(|s| **s < 0) {
        return Err(format!("{s} is negative: a seed is 0 or more"));
    }
    if let Some(i) = (1..list.len()).find(|&i| list[..i].contains(&list[i])) {
        return Err(format!("gives seed {} twice", list[i]));
    }
    Ok(list.into_iter().map(|s| s as u64).collect())
}

/// The dotted keys of `table`'s leaves in the order the file gives them (`toml`'s tables are
/// sorted by key; a study's first varied key is the one its file names first).
pub fn file_order(text: &str, table: &str) -> Vec<String> {
    let mut out = Vec::new();
    if let Ok(doc) = text.parse::<toml_edit::DocumentMut>() {
        if let Some(t) = doc.get(table).and_then(toml_edit::Item::as_table_like) {
            walk(t, "", &mut out);
        }
    }
    out
}

fn walk(t: &dyn toml_edit::TableLike, prefix: &str, out: &mut Vec<String>) {
    for (key, item) in t.iter() {
        let key = if prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{prefix}.{key}")
        };
        match item.as_table_like() {
            Some(inner) if !(inner.contains_key("from") || inner.contains_key("to")) => {
                walk(inner, &key, out)
            }
            _ => out.push(key),
        }
    }
}

/// `leaves` in the order of `order` (keys it lacks last, as they were).
pub fn in_order<T>(mut leaves: Vec<(String, T)>, order: &[String]) -> Vec<(String, T)> {
    leaves.sort_by_key(|(k, _)| order.iter().position(|o| o == k).unwrap_or(usize::MAX));
    leaves
}
