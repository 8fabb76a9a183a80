//! `[[controllers]]`: controller groups. Each group is its own controller process (or, with
//! `host = "remote"`, a process on another host that `fleet join` runs) in charge of some of
//! the fleet's robots. Without `[[controllers]]` the run has one group, [`DEFAULT_GROUP`], with
//! every robot and the `[controller]` program.

use serde::{Deserialize, Serialize};

use super::raw::{ControllerSection, RawGroup};
use super::validate::{controller_settings, Checker};
use super::{settings, ControllerProgram, ScenarioError};
use crate::services::{is_group_name, MAX_GROUP_NAME};
use crate::wire::MAX_GROUPS;

mod choose;
pub use choose::{choose, group_names, GroupChoice};

/// The name of the one group of a scenario without `[[controllers]]`.
pub const DEFAULT_GROUP: &str = "fleet";

/// Where a group's controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Host {
    /// Started and supervised by the manager, beside the sim.
    #[default]
    Local,
    /// Run by `fleet join` on another host, its samples relayed over Zenoh.
    Remote,
}

impl Host {
    pub fn is_local(&self) -> bool {
        *self == Host::Local
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Host::Local => "local",
            Host::Remote => "remote",
        }
    }
}

/// One controller group, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// 1 to 32 characters of `A-Z a-z 0-9 _ -`: it goes into service names and Zenoh keys.
    pub name: String,
    /// The robots it drives, ascending ids of the final fleet. Its command samples hold one
    /// command per robot, in this order.
    pub robots: Vec<usize>,
    /// Its program (`command`; without one, the built-in controller). A remote group's is
    /// the one `fleet join` runs.
    pub program: ControllerProgram,
    /// Its `settings`, as `controller.KEY=VALUE` laid over `[controller]` for this group only.
    pub settings: Vec<String>,
    pub host: Host,
    /// Whether its controller runs collision avoidance (its resolved
    /// `controller.avoidance.enabled`): a group with avoidance treats the robots of groups
    /// without it as non-cooperative.
    pub avoidance: bool,
}

impl Group {
    /// The group of a scenario without `[[controllers]]`.
    pub fn whole_fleet(robots: usize, program: ControllerProgram, avoidance: bool) -> Self {
        Self {
            name: DEFAULT_GROUP.to_owned(),
            robots: (0..robots).collect(),
            program,
            settings: Vec::new(),
            host: Host::Local,
            avoidance,
        }
    }
}

/// `controllers[1] ("candidate")`: how a group is named in errors.
pub(super) fn group_key(i: usize, name: &str) -> String {
    format!("controllers[{i}] ({name:?})")
}

/// Checks and resolves `[[controllers]]` against a fleet of `robots` robots.
pub(super) fn resolve(
    c: &Checker,
    raw: &[RawGroup],
    controller: &ControllerSection,
    robots: usize,
) -> Result<Vec<Group>, ScenarioError> {
    if raw.len() > MAX_GROUPS {
        return Err(c.fail(
            "controllers",
            format!("{} groups, over the limit of {MAX_GROUPS}", raw.len()),
        ));
    }
    if controller.command.is_some() {
        return Err(c.fail(
            "controller.command",
            "with [[controllers]], each group names its own program (`command` in its \
             [[controllers]] entry; without one, the built-in controller)",
        ));
    }
    let mut owner: Vec<Option<usize>> = vec![None; robots];
    let mut rest: Option<usize> = None;
    let mut groups = Vec::with_capacity(raw.len());
    for (i, g) in raw.iter().enumerate() {
        let key = group_key(i, &g.name);
        if !is_group_name(&g.name) {
            return Err(c.fail(
                format!("controllers[{i}].name"),
                format!(
                    "{:?} is not a group name: 1 to {MAX_GROUP_NAME} characters of A-Z a-z \
                     0-9 _ -",
                    g.name
                ),
            ));
        }
        if let Some(j) = raw[..i].iter().position(|h| h.name == g.name) {
            return Err(c.fail(
                format!("{key}.name"),
                format!("the name is already taken by controllers[{j}]"),
            ));
        }
        let ids = match robot_set(&g.robots, robots)
            .map_err(|why| c.fail(format!("{key}.robots"), why))?
        {
            RobotSet::Rest => {
                if let Some(j) = rest {
                    let other = group_key(j, &raw[j].name);
                    return Err(c.fail(
                        format!("{key}.robots"),
                        format!("\"rest\" is already claimed by {other}: only one group may take the rest"),
                    ));
                }
                rest = Some(i);
                Vec::new()
            }
            RobotSet::Ids(ids) => ids,
        };
        for &id in &ids {
            if let Some(j) = owner[id] {
                let other = group_key(j, &raw[j].name);
                return Err(c.fail(
                    format!("{key}.robots"),
                    format!("robot {id} is already in {other}: every robot belongs to exactly one group"),
                ));
            }
            owner[id] = Some(i);
        }
        let program = match &g.command {
            None => ControllerProgram::Builtin,
            Some(v) => ControllerProgram::from_value(v)
                .map_err(|why| c.fail(format!("{key}.command"), why))?,
        };
        if g.host == Host::Remote && g.command.is_some() {
            return Err(c.fail(
                format!("{key}.command"),
                "a remote group's program is the one `fleet join --controller CMD` runs on its \
                 host: leave `command` out",
            ));
        }
        let settings = flat_settings(&g.settings)
            .into_iter()
            .map(|(k, v)| {
                settings::check_swap_setting(&k)
                    .map_err(|why| c.fail(format!("{key}.settings"), format!("`{k}`: {why}")))?;
                Ok(format!("{k}={v}"))
            })
            .collect::<Result<Vec<_>, ScenarioError>>()?;
        let avoidance = group_avoidance(c, &key, controller, &settings)?;
        groups.push(Group {
            name: g.name.clone(),
            robots: ids,
            program,
            settings,
            host: g.host,
            avoidance,
        });
    }
    let unclaimed: Vec<usize> = (0..robots).filter(|&r| owner[r].is_none()).collect();
    match rest {
        Some(i) if unclaimed.is_empty() => {
            return Err(c.fail(
                format!("{}.robots", group_key(i, &raw[i].name)),
                "\"rest\" is empty: every robot is already in another group",
            ))
        }
        Some(i) => groups[i].robots = unclaimed,
        None if !unclaimed.is_empty() => {
            return Err(c.fail(
                "controllers",
                format!(
                    "robot{} {} belong{} to no group: claim {} or give one group \
                     `robots = \"rest\"`",
                    if unclaimed.len() == 1 { "" } else { "s" },
                    list_ids(&unclaimed),
                    if unclaimed.len() == 1 { "s" } else { "" },
                    if unclaimed.len() == 1 { "it" } else { "them" },
                ),
            ))
        }
        None => {}
    }
    for (i, g) in groups.iter().enumerate() {
        if g.robots.is_empty() {
            return Err(c.fail(
                format!("{}.robots", group_key(i, &g.name)),
                "the group has no robot",
            ));
        }
    }
    Ok(groups)
}

/// A group's `settings`, checked by laying them over `[controller]` as the group's controller
/// will; returns whether the group runs avoidance.
fn group_avoidance(
    c: &Checker,
    key: &str,
    controller: &ControllerSection,
    sets: &[String],
) -> Result<bool, ScenarioError> {
    let rekey = |e: ScenarioError| match e {
        ScenarioError::Invalid {
            path,
            key: k,
            message,
        } => ScenarioError::Invalid {
            path,
            key: format!("{key}.settings: {k}"),
            message,
        },
        other => other,
    };
    if sets.is_empty() {
        return Ok(controller.avoidance.enabled);
    }
    let mut table = toml::Table::new();
    let section = toml::Value::try_from(controller).map_err(ScenarioError::Freeze)?;
    table.insert("controller".into(), section);
    for set in sets {
        settings::apply_set(&mut table, set).map_err(rekey)?;
    }
    let section: ControllerSection = table
        .remove("controller")
        .expect("inserted above")
        .try_into()
        .map_err(|e: toml::de::Error| c.fail(format!("{key}.settings"), e.message().to_owned()))?;
    let (_, _, avoidance) = controller_settings(c, &section).map_err(rekey)?;
    Ok(avoidance.enabled)
}

/// `settings = { "controller.parking.k1" = 0.8 }` or, written as nested tables,
/// `settings = { controller.parking.k1 = 0.8 }`: both as dotted keys and values.
fn flat_settings(table: &toml::Table) -> Vec<(String, toml::Value)> {
    fn walk(prefix: &str, table: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
        for (k, v) in table {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(inner) => walk(&key, inner, out),
                value => out.push((key, value.clone())),
            }
        }
    }
    let mut out = Vec::new();
    walk("", table, &mut out);
    out
}

enum RobotSet {
    Rest,
    Ids(Vec<usize>),
}

/// `"rest"`, or a list of ids and inclusive ranges (`[0, 1, "10-19"]`), ascending, each once.
fn robot_set(value: &toml::Value, robots: usize) -> Result<RobotSet, String> {
    const FORM: &str = "give \"rest\" or a list of robot ids and inclusive ranges, e.g. \
                        [0, 1, \"10-19\"]";
    let items = match value {
        toml::Value::String(s) if s == "rest" => return Ok(RobotSet::Rest),
        toml::Value::Array(items) => items,
        other => return Err(format!("{other} is not a robot set: {FORM}")),
    };
    let mut ids = Vec::new();
    for item in items {
        let (low, high) = match item {
            toml::Value::Integer(id) => (*id, *id),
            toml::Value::String(s) => range(s).ok_or_else(|| {
                format!("{s:?} is neither an id nor a range like \"10-19\": {FORM}")
            })?,
            other => return Err(format!("{other} is neither an id nor a range: {FORM}")),
        };
        if low < 0 {
            return Err(format!("{low} is not a robot id (ids count from 0)"));
        }
        if low > high {
            return Err(format!("the range {low}-{high} runs backwards"));
        }
        if high as u64 >= robots as u64 {
            return Err(format!(
                "robot {high} is not in the fleet: its robots are 0-{} ({robots})",
                robots.saturating_sub(1)
            ));
        }
        ids.extend(low as usize..=high as usize);
    }
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("robot {} is listed twice", w[0]));
    }
    Ok(RobotSet::Ids(ids))
}

fn range(s: &str) -> Option<(i64, i64)> {
    let s = s.trim();
    if let Ok(id) = s.parse::<i64>() {
        return Some((id, id));
    }
    let (a, b) = s.split_once('-')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

/// Ids as inclusive ranges: `0-9,12,20-29` (for messages and `fleet list`).
pub fn list_ids(ids: &[usize]) -> String {
    ranges_of(ids)
        .iter()
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// Ascending ids as inclusive runs.
pub fn ranges_of(ids: &[usize]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for &id in ids {
        match out.last_mut() {
            Some((_, b)) if *b + 1 == id => *b = id,
            _ => out.push((id, id)),
        }
    }
    out
}

/// A group's robots as written in a frozen scenario: single ids as integers, runs as
/// `"a-b"`.
pub(super) fn frozen_robot_set(ids: &[usize]) -> toml::Value {
    toml::Value::Array(
        ranges_of(ids)
            .into_iter()
            .map(|(a, b)| {
                if a == b {
                    toml::Value::Integer(a as i64)
                } else {
                    toml::Value::String(format!("{a}-{b}"))
                }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests;
