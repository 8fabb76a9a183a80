//! `docs/PROTOCOL.md` is the contract for controllers written in other languages, so its tables
//! must be the code's: every wire type's name, size, alignment and fields (offset, name, type,
//! in order), the layout fingerprint and its canonical text, the schema version in the title,
//! and every service's iceoryx2 settings, read back from services opened by the very functions
//! every process uses (a setting that depends on the number of controller groups G is a
//! formula in G in the doc, checked at G = 1, 2, 3 and 16).

use core::mem::{align_of, offset_of, size_of};
use std::collections::BTreeMap;

use fleet_protocol::layout::{self, Field, TypeLayout, LAYOUTS, LAYOUT_FINGERPRINT};
use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::{
    ControlRequest, RunStatus, SwapReply, SwapRequest, SCHEMA_VERSION, SWAP_TEXT_LEN,
};
use iceoryx2::prelude::{PortFactory, ZeroCopySend};
use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};

const DOC: &str = "docs/PROTOCOL.md";

fn doc() -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(DOC);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The cells of a table row, trimmed, backticks removed.
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    inner
        .split('|')
        .map(|c| c.trim().replace('`', ""))
        .collect()
}

/// A heading, the column names of the first table under it, and that table's rows.
type Section = (String, Vec<String>, Vec<Vec<String>>);

/// The heading line that starts with `prefix` (exactly one), and the first table after it:
/// its column names and its rows.
fn section(doc: &str, prefix: &str) -> Result<Section, String> {
    let lines: Vec<&str> = doc.lines().collect();
    let at: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].starts_with(prefix))
        .collect();
    let &[start] = at.as_slice() else {
        return Err(format!(
            "{DOC}: {} headings start with {prefix:?}, want 1",
            at.len()
        ));
    };
    let mut i = start + 1;
    while i < lines.len() && !lines[i].starts_with('|') {
        if lines[i].starts_with('#') {
            return Err(format!("{DOC}: no table under {:?}", lines[start]));
        }
        i += 1;
    }
    if i + 1 >= lines.len() {
        return Err(format!("{DOC}: no table under {:?}", lines[start]));
    }
    let columns = cells(lines[i]);
    let mut rows = Vec::new();
    i += 2; // the column names, then the |---| line
    while i < lines.len() && lines[i].starts_with('|') {
        rows.push(cells(lines[i]));
        i += 1;
    }
    Ok((lines[start].to_owned(), columns, rows))
}

macro_rules! layout {
    ($t:ty, $name:literal, { $($field:ident : $ty:expr),* $(,)? }) => {
        TypeLayout {
            type_name: $name,
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: &[$(Field { name: stringify!($field), ty: $ty, offset: offset_of!($t, $field) }),*],
        }
    };
}

const TEXT: &str = "u8[2048]";

/// The wire types a controller never touches (the manager's and the sim's), documented too.
fn other_layouts() -> Vec<TypeLayout> {
    assert_eq!(SWAP_TEXT_LEN, 2048, "update TEXT");
    vec![
        layout!(RunStatus, "fleet::RunStatus", {
            schema_version: "u32", phase: "u32", tick: "u64", sim_time: "f64", duration: "f64",
            robots_total: "u32", robots_done: "u32", deadline_misses: "u64",
            watchdog_stops: "u64", realtime_factor: "f64", active_epoch: "u32",
            newest_epoch_seen: "u32", watchdog_active: "u32", waiting_for: "u32",
            refused_epoch: "u32", refusal: "u32", group_count: "u32", watchdog_groups: "u32",
            waiting_groups: "u32", detached_groups: "u32", active_epochs: "u32[16]",
            newest_epochs_seen: "u32[16]", group_deadline_misses: "u64[16]",
        }),
        layout!(ControlRequest, "fleet::ControlRequest", {
            schema_version: "u32", kind: "u32", epoch: "u32", group: "u32",
            not_before_tick: "u64", request_id: "u64",
        }),
        layout!(SwapRequest, "fleet::SwapRequest", {
            schema_version: "u32", controller_len: "u32", sets_len: "u32", command_len: "u32",
            controller: TEXT, sets: TEXT, command: TEXT, group_len: "u32", group: "u8[64]",
        }),
        layout!(SwapReply, "fleet::SwapReply", {
            schema_version: "u32", verdict: "u32", from_epoch: "u32", to_epoch: "u32",
            at_tick: "u64", message_len: "u32", _reserved: "u32", message: TEXT,
        }),
    ]
}

/// The differences between a type's table in the doc and its layout in the code.
fn layout_differences(doc: &str, t: &TypeLayout) -> Vec<String> {
    let (heading, columns, rows) = match section(doc, &format!("### `{}`", t.type_name)) {
        Ok(s) => s,
        Err(e) => return vec![e],
    };
    let mut diffs = Vec::new();
    let want_heading = format!(
        "### `{}` — {} bytes, align {}",
        t.type_name, t.size, t.align
    );
    if heading.trim() != want_heading {
        diffs.push(format!(
            "{DOC}: heading {heading:?}, the code says {want_heading:?}"
        ));
    }
    if columns[..columns.len().min(3)] != ["offset", "field", "type"] {
        diffs.push(format!(
            "{DOC}, {}: columns {columns:?}, want offset | field | type | meaning",
            t.type_name
        ));
        return diffs;
    }
    for (i, f) in t.fields.iter().enumerate() {
        let want = [f.offset.to_string(), f.name.to_owned(), f.ty.to_owned()];
        match rows.get(i) {
            Some(row) if row.len() >= 3 && row[..3] == want => {}
            Some(row) => diffs.push(format!(
                "{DOC}, {} row {}: the doc says {:?}, the code {:?}",
                t.type_name,
                i + 1,
                &row[..row.len().min(3)],
                want
            )),
            None => diffs.push(format!(
                "{DOC}, {}: no row {} (the code has field {:?} at offset {})",
                t.type_name,
                i + 1,
                f.name,
                f.offset
            )),
        }
    }
    for (i, row) in rows.iter().enumerate().skip(t.fields.len()) {
        diffs.push(format!(
            "{DOC}, {} row {}: {:?} is not a field of the code's type",
            t.type_name,
            i + 1,
            row
        ));
    }
    diffs
}

#[test]
fn every_wire_type_has_its_table_in_the_doc() {
    let doc = doc();
    let others = other_layouts();
    let mut diffs = Vec::new();
    for t in LAYOUTS.iter().chain(&others) {
        diffs.extend(layout_differences(&doc, t));
    }
    assert!(diffs.is_empty(), "\n{}", diffs.join("\n"));
}

/// The hand-written field types of the extra layouts tile their types exactly (the same check
/// `layout.rs` makes for `LAYOUTS`), and their type names are the ones iceoryx2 checks.
#[test]
fn the_extra_layouts_are_right() {
    for t in other_layouts() {
        let mut end = 0;
        for f in t.fields {
            assert_eq!(
                f.offset, end,
                "{}.{}: a gap or an overlap",
                t.type_name, f.name
            );
            end = f.offset
                + layout::size_of_ty(f.ty)
                    .unwrap_or_else(|| panic!("{}.{}: unknown field type", t.type_name, f.name));
        }
        assert!(
            end <= t.size && t.size - end < t.align,
            "{}: fields end at {end}, the type is {} bytes",
            t.type_name,
            t.size
        );
    }
    // SAFETY: type_name only returns the `#[type_name]` string.
    let names = unsafe {
        [
            RunStatus::type_name(),
            ControlRequest::type_name(),
            SwapRequest::type_name(),
            SwapReply::type_name(),
        ]
    };
    let table: Vec<_> = other_layouts().iter().map(|t| t.type_name).collect();
    assert_eq!(names.to_vec(), table);
}

#[test]
fn the_title_names_the_schema_version() {
    let doc = doc();
    let title = doc.lines().next().unwrap_or_default();
    let want = format!("# The fleet protocol, wire schema {SCHEMA_VERSION}");
    assert_eq!(title, want, "{DOC}: the title must name SCHEMA_VERSION");
}

#[test]
fn the_fingerprint_and_its_canonical_text_are_the_code_s() {
    let doc = doc();
    let want =
        format!("Layout fingerprint of schema {SCHEMA_VERSION}: `{LAYOUT_FINGERPRINT:#018x}`.");
    assert!(
        doc.lines().any(|l| l == want),
        "{DOC} must have the line {want:?}"
    );
    // Every other 64-bit hex number in the doc is the fingerprint too (a stale copy is wrong),
    // except FNV-1a's offset basis.
    let hex: Vec<&str> = doc
        .match_indices("0x")
        .map(|(i, _)| &doc[i..])
        .map(|s| {
            let digits = s[2..].chars().take_while(char::is_ascii_hexdigit).count();
            &s[..2 + digits]
        })
        .filter(|s| s.len() == 18)
        .collect();
    for h in hex {
        let value = u64::from_str_radix(&h[2..], 16).unwrap();
        assert!(
            value == LAYOUT_FINGERPRINT || value == 0xcbf2_9ce4_8422_2325,
            "{DOC} prints {h}, but the layout fingerprint is {LAYOUT_FINGERPRINT:#018x}"
        );
    }
    let (_, after) = doc
        .split_once("## The layout fingerprint")
        .expect("a section '## The layout fingerprint'");
    let (_, block) = after
        .split_once("```text\n")
        .expect("a ```text block in it");
    let (text, _) = block.split_once("```").expect("the block's end");
    assert_eq!(
        text,
        layout::canonical_text(),
        "{DOC}: the canonical text differs from layout::canonical_text()"
    );
}

/// Every `pub const NAME: &str = "fleet/…"` of services.rs.
fn service_names() -> Vec<String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/services.rs");
    let source = std::fs::read_to_string(path).unwrap();
    source
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub const "))
        .filter_map(|l| l.split_once(": &str = \"").map(|(_, v)| v))
        .filter_map(|v| v.split_once('"').map(|(name, _)| name.to_owned()))
        .collect()
}

fn type_text(t: &TypeDetail) -> String {
    match t.variant() {
        TypeVariant::Dynamic => format!("slice of {}", t.type_name()),
        TypeVariant::FixedSize => t.type_name().to_string(),
    }
}

type Settings = BTreeMap<&'static str, String>;

fn pub_sub(s: &iceoryx2::service::static_config::publish_subscribe::StaticConfig) -> Settings {
    let types = s.message_type_details();
    [
        ("pattern", "publish-subscribe".to_owned()),
        ("payload", type_text(&types.payload)),
        ("user header", type_text(&types.user_header)),
        ("max publishers", s.max_publishers().to_string()),
        ("max subscribers", s.max_subscribers().to_string()),
        ("max nodes", s.max_nodes().to_string()),
        (
            "subscriber max buffer size",
            s.subscriber_max_buffer_size().to_string(),
        ),
        ("history size", s.history_size().to_string()),
        ("safe overflow", s.has_safe_overflow().to_string()),
    ]
    .into_iter()
    .collect()
}

fn event(s: &iceoryx2::service::static_config::event::StaticConfig) -> Settings {
    [
        ("pattern", "event".to_owned()),
        ("max notifiers", s.max_notifiers().to_string()),
        ("max listeners", s.max_listeners().to_string()),
        ("max nodes", s.max_nodes().to_string()),
    ]
    .into_iter()
    .collect()
}

/// The doc's heading for a service of services.rs: a group's own services are documented once,
/// as `fleet/commands/<group>` and `fleet/handover/<group>`.
fn documented_name(name: &str) -> String {
    if name == services::COMMAND_SERVICE || name == services::HANDOVER_SERVICE {
        format!("{name}/<group>")
    } else {
        name.to_owned()
    }
}

/// The settings of every service, read from services opened through `services.rs`, for a run
/// of `groups` groups (a group's own services are opened for one named `fleet`).
fn opened_settings(domain: &str, groups: usize) -> BTreeMap<String, Settings> {
    let node = create_node(domain, "protocol-doc-test").unwrap();
    let mut all = BTreeMap::new();
    let mut put = |name: &str, s: Settings| {
        all.insert(name.to_owned(), s);
    };
    put(
        services::STATE_SERVICE,
        pub_sub(
            services::state_service(&node, groups)
                .unwrap()
                .static_config(),
        ),
    );
    put(
        "fleet/commands/<group>",
        pub_sub(
            services::command_service(&node, "fleet")
                .unwrap()
                .static_config(),
        ),
    );
    put(
        services::STATUS_SERVICE,
        pub_sub(services::status_service(&node).unwrap().static_config()),
    );
    put(
        services::CONTROL_SERVICE,
        pub_sub(services::control_service(&node).unwrap().static_config()),
    );
    put(
        "fleet/handover/<group>",
        pub_sub(
            services::handover_service(&node, "fleet")
                .unwrap()
                .static_config(),
        ),
    );
    put(
        services::DESCRIPTION_SERVICE,
        pub_sub(
            services::description_service(&node)
                .unwrap()
                .static_config(),
        ),
    );
    put(
        services::STATE_READY_EVENT,
        event(
            services::state_ready_event(&node, groups)
                .unwrap()
                .static_config(),
        ),
    );
    put(
        services::COMMANDS_READY_EVENT,
        event(
            services::commands_ready_event(&node, groups)
                .unwrap()
                .static_config(),
        ),
    );
    let swap = services::swap_service(&node, services::SwapEnd::Server).unwrap();
    let s = swap.static_config();
    put(
        services::SWAP_SERVICE,
        [
            ("pattern", "request-response".to_owned()),
            (
                "request",
                type_text(&s.request_message_type_details().payload),
            ),
            (
                "response",
                type_text(&s.response_message_type_details().payload),
            ),
            ("max servers", s.max_servers().to_string()),
            ("max clients", s.max_clients().to_string()),
            ("max nodes", s.max_nodes().to_string()),
        ]
        .into_iter()
        .collect(),
    );
    all
}

/// A setting's value as the doc gives it, for a run of `groups` groups: a number, or a formula
/// in `G` (the number of groups) of integers, `+`, products (`3G`, `3*G`) and `max(a, b)`.
/// `None`: not a number nor such a formula (then the cell is compared as text).
fn evaluate(cell: &str, groups: u64) -> Option<u64> {
    fn expr(s: &[u8], i: &mut usize, g: u64) -> Option<u64> {
        let mut sum = term(s, i, g)?;
        while s.get(*i) == Some(&b'+') {
            *i += 1;
            sum += term(s, i, g)?;
        }
        Some(sum)
    }
    fn term(s: &[u8], i: &mut usize, g: u64) -> Option<u64> {
        let mut product = factor(s, i, g)?;
        loop {
            match s.get(*i) {
                Some(b'*') => *i += 1,
                Some(b'G' | b'm' | b'(') => {}
                Some(c) if c.is_ascii_digit() => {}
                _ => return Some(product),
            }
            product *= factor(s, i, g)?;
        }
    }
    fn factor(s: &[u8], i: &mut usize, g: u64) -> Option<u64> {
        let rest = &s[*i..];
        if rest.first() == Some(&b'G') {
            *i += 1;
            Some(g)
        } else if rest.starts_with(b"max(") {
            *i += 4;
            let a = expr(s, i, g)?;
            (s.get(*i) == Some(&b',')).then_some(())?;
            *i += 1;
            let b = expr(s, i, g)?;
            (s.get(*i) == Some(&b')')).then_some(())?;
            *i += 1;
            Some(a.max(b))
        } else if rest.first() == Some(&b'(') {
            *i += 1;
            let a = expr(s, i, g)?;
            (s.get(*i) == Some(&b')')).then_some(())?;
            *i += 1;
            Some(a)
        } else {
            let digits = rest.iter().take_while(|c| c.is_ascii_digit()).count();
            *i += digits;
            std::str::from_utf8(&rest[..digits]).ok()?.parse().ok()
        }
    }
    let s: Vec<u8> = cell.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut i = 0;
    let value = expr(&s, &mut i, groups)?;
    (i == s.len()).then_some(value)
}

#[test]
fn the_formula_reader_reads_the_doc_s_formulas() {
    assert_eq!(evaluate("16", 3), Some(16));
    assert_eq!(evaluate("3G + 2", 3), Some(11));
    assert_eq!(evaluate("max(16, 4G + 8)", 1), Some(16));
    assert_eq!(evaluate("max(16, 4G + 8)", 3), Some(20));
    assert_eq!(evaluate("2 * 16 + 2", 1), Some(34));
    assert_eq!(evaluate("true", 1), None);
    assert_eq!(evaluate("slice of u8", 1), None);
}

/// The groups counts the settings are checked at: one (every scenario without
/// `[[controllers]]`), a few, and the most.
const GROUP_COUNTS: [usize; 4] = [1, 2, 3, fleet_protocol::wire::MAX_GROUPS];

#[test]
fn every_service_is_documented_with_its_settings() {
    let opened: Vec<(usize, BTreeMap<String, Settings>)> = GROUP_COUNTS
        .iter()
        .map(|&groups| {
            let domain = format!("protocol-doc-{}-g{groups}", std::process::id());
            let opened = opened_settings(&domain, groups);
            // The node and its services are gone: remove the domain's global segment too.
            let config = fleet_protocol::domain::domain_config(&domain).unwrap();
            // SAFETY: the only node of this test's own domain is gone.
            let _ =
                unsafe { iceoryx2::testing::remove_global_mgmt_segment::<services::Ipc>(&config) };
            (groups, opened)
        })
        .collect();

    let doc = doc();
    let mut diffs = Vec::new();
    let names = service_names();
    assert!(names.len() >= 9, "services.rs: found only {names:?}");
    for name in names.iter().map(|n| documented_name(n)) {
        let Some(_) = opened[0].1.get(&name) else {
            diffs.push(format!(
                "services.rs names {name}, which this test does not open: add it to \
                 opened_settings"
            ));
            continue;
        };
        let (_, columns, rows) = match section(&doc, &format!("### `{name}`")) {
            Ok(s) => s,
            Err(e) => {
                diffs.push(e);
                continue;
            }
        };
        if columns != ["setting", "value"] {
            diffs.push(format!(
                "{DOC}, {name}: columns {columns:?}, want setting | value"
            ));
            continue;
        }
        let documented: BTreeMap<&str, &str> = rows
            .iter()
            .filter(|r| r.len() == 2)
            .map(|r| (r[0].as_str(), r[1].as_str()))
            .collect();
        for (groups, all) in &opened {
            let want = &all[&name];
            for (key, value) in want {
                let Some(&v) = documented.get(key) else {
                    if *groups == 1 {
                        diffs.push(format!(
                            "{DOC}, {name}: no row {key:?} (the code says {value:?})"
                        ));
                    }
                    continue;
                };
                let doc_value = match (evaluate(v, *groups as u64), value.parse::<u64>()) {
                    (Some(n), Ok(_)) => n.to_string(),
                    _ => v.to_owned(),
                };
                if doc_value != *value {
                    diffs.push(format!(
                        "{DOC}, {name}: {key} is {v:?} in the doc ({doc_value} for {groups} \
                         groups), {value:?} in the code"
                    ));
                }
            }
            if *groups == 1 {
                for key in documented.keys().filter(|k| !want.contains_key(**k)) {
                    diffs.push(format!(
                        "{DOC}, {name}: row {key:?} is not a setting this test checks"
                    ));
                }
            }
        }
    }
    assert!(diffs.is_empty(), "\n{}", diffs.join("\n"));
}

/// The (word, name) rows of the table under `heading`.
fn words(doc: &str, heading: &str) -> Result<Vec<(String, String)>, String> {
    let (_, _, rows) = section(doc, heading)?;
    Ok(rows
        .iter()
        .filter(|r| r.len() >= 2)
        .map(|r| (r[0].clone(), r[1].clone()))
        .collect())
}

fn want(pairs: &[(u32, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(w, n)| (w.to_string(), n.to_string()))
        .collect()
}

/// Every word a reader may meet is in the doc, with its number, and nothing else.
#[test]
fn every_wire_word_is_documented() {
    use fleet_protocol::wire::{
        ControlKind, Refusal, RobotStatus, RunPhase, TaskPhase, TaskStatus, WaitReason,
        STATE_FLAG_END_OF_RUN,
    };
    let doc = doc();
    let all = |decode: fn(u32) -> Option<String>| -> Vec<(u32, String)> {
        (0..256).filter_map(|w| decode(w).map(|n| (w, n))).collect()
    };
    let robot_status = all(|w| RobotStatus::from_wire(w).map(|s| s.as_str().to_owned()));
    let wait_reason = all(|w| WaitReason::from_wire(w).map(|s| s.as_str().to_owned()));
    let refusal: Vec<u32> = (0..256)
        .filter(|&w| Refusal::from_wire(w).is_some())
        .collect();
    let expected: Vec<(&str, Vec<(String, String)>)> = vec![
        (
            "### RobotStatus",
            robot_status
                .iter()
                .map(|(w, n)| (w.to_string(), n.clone()))
                .collect(),
        ),
        (
            "### WaitReason",
            wait_reason
                .iter()
                .map(|(w, n)| (w.to_string(), n.clone()))
                .collect(),
        ),
        (
            "### TaskStatus",
            want(&[
                (TaskStatus::Active as u32, "active"),
                (TaskStatus::Done as u32, "done"),
            ]),
        ),
        (
            "### TaskPhase",
            want(&[
                (TaskPhase::Parking as u32, "parking"),
                (TaskPhase::Tracking as u32, "tracking"),
            ]),
        ),
        (
            "### RunPhase",
            want(&[
                (
                    RunPhase::WaitingForController as u32,
                    "waiting-for-controller",
                ),
                (RunPhase::Running as u32, "running"),
                (RunPhase::Finished as u32, "finished"),
                (RunPhase::Ending as u32, "ending"),
            ]),
        ),
        (
            "### ControlKind",
            want(&[
                (ControlKind::Activate as u32, "activate"),
                (ControlKind::Detach as u32, "detach"),
            ]),
        ),
        (
            "### State flags",
            want(&[(STATE_FLAG_END_OF_RUN, "STATE_FLAG_END_OF_RUN")]),
        ),
    ];
    let mut diffs = Vec::new();
    for (heading, want) in expected {
        match words(&doc, heading) {
            Ok(got) if got == want => {}
            Ok(got) => diffs.push(format!(
                "{DOC}, {heading}: the doc has {got:?}, the code {want:?}"
            )),
            Err(e) => diffs.push(e),
        }
    }
    match words(&doc, "### Refusal") {
        Ok(got) => {
            let got: Vec<String> = got.into_iter().map(|(w, _)| w).collect();
            let want: Vec<String> = refusal.iter().map(u32::to_string).collect();
            if got != want {
                diffs.push(format!(
                    "{DOC}, ### Refusal: words {got:?}, the code {want:?}"
                ));
            }
        }
        Err(e) => diffs.push(e),
    }
    assert!(diffs.is_empty(), "\n{}", diffs.join("\n"));
}

/// The keys of a JSON object.
fn keys(v: &serde_json::Value) -> Vec<String> {
    v.as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default()
}

/// The union of the keys of several JSON objects, as one object with null values.
fn union(objects: impl IntoIterator<Item = serde_json::Value>) -> serde_json::Value {
    let mut all = serde_json::Map::new();
    for o in objects {
        for k in keys(&o) {
            all.insert(k, serde_json::Value::Null);
        }
    }
    serde_json::Value::Object(all)
}

/// Every key of the description's JSON (top level, a robot, its params, its reference, the
/// referee, a group) has its row in the doc: of a fleet with park, trajectory and path tasks.
#[test]
fn every_description_key_is_documented() {
    use fleet_protocol::scenario::{self, Overrides};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/mixed.toml");
    let s = scenario::load(&path, &Overrides::default()).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&fleet_protocol::description::to_json(&s)).unwrap();
    let robots = json["robots"].as_array().unwrap();
    let robot = union(robots.iter().cloned());
    let references: Vec<serde_json::Value> = robots
        .iter()
        .filter_map(|r| r.get("reference").cloned())
        .collect();
    let reference = union(references.iter().cloned());
    let cubic = union(references.iter().filter_map(|r| r.get("cubic").cloned()));
    let spline = union(references.iter().filter_map(|r| r.get("spline").cloned()));
    for (name, object) in [
        ("reference", &reference),
        ("cubic", &cubic),
        ("spline", &spline),
    ] {
        assert!(!keys(object).is_empty(), "mixed.toml has no {name}");
    }
    let group = &json["groups"][0];
    let doc = doc();
    let mut diffs = Vec::new();
    for (heading, object) in [
        ("## The fleet description (JSON)", &json),
        ("`robots[i]`:", &robot),
        ("`robots[i].reference`:", &reference),
        ("`reference.cubic`:", &cubic),
        ("`reference.spline`:", &spline),
        ("`referee`:", &json["referee"]),
        ("`groups[g]`:", group),
    ] {
        let rows = match section(&doc, heading) {
            Ok((_, _, rows)) => rows,
            Err(e) => {
                diffs.push(e);
                continue;
            }
        };
        let mut documented: Vec<String> = rows.iter().map(|r| r[0].clone()).collect();
        let mut want = keys(object);
        documented.sort();
        want.sort();
        if documented != want {
            diffs.push(format!(
                "{DOC}, {heading}: keys {documented:?}, the description has {want:?}"
            ));
        }
    }
    let params = section(&doc, "`robots[i]`:")
        .ok()
        .and_then(|(_, _, rows)| rows.into_iter().find(|r| r[0] == "params"))
        .map(|r| r.join(" "))
        .unwrap_or_default();
    for key in keys(&robots[0]["params"]) {
        if !params.contains(&key) {
            diffs.push(format!("{DOC}: the `params` row does not name {key}"));
        }
    }
    assert!(diffs.is_empty(), "\n{}", diffs.join("\n"));
}
