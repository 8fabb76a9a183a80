//! Robot–robot contacts through the real binaries: summary.json's `collisions` (contact starts,
//! in all and per robot) and `min_clearance_m` (the smallest footprint-to-footprint distance
//! over the run), `fleet report` showing them, and the recording's `/robots/status` carrying
//! them.

use std::path::Path;
use std::time::Duration;

use fleet_tests::*;
use serde_json::Value;

/// `fleet run` to its end (lockstep, the default); exit 0, nothing left. The report and
/// summary.json.
fn run(dir: &Path, name: &str, scenario_text: &str) -> (String, Value) {
    run_with(dir, name, scenario_text, &[])
}

fn run_with(dir: &Path, name: &str, scenario_text: &str, args: &[&str]) -> (String, Value) {
    let scenario = write_scenario(dir, &format!("{name}.toml"), scenario_text);
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .arg("--no-plot")
        .args(args);
    let stdout = run_to_success(cmd, name, Duration::from_secs(120));
    (stdout, read_json(&out.join("summary.json")))
}

fn robots(s: &Value) -> &Vec<Value> {
    s["per_robot"].as_array().unwrap()
}

/// Two robots on the x axis, each parking at the other's start facing the same way: with
/// nothing to keep them apart they drive into each other and push.
const HEAD_ON: &str = "[scenario]\nname = \"head-on\"\nduration = 12.0\n\
    [world]\nsize = [20.0, 10.0]\n\
    [[robots]]\nstart = [-3.0, 0.0, 0.0]\npark = [3.0, 0.0, 0.0]\n\
    [[robots]]\nstart = [3.0, 0.0, 3.14159265]\npark = [-3.0, 0.0, 3.14159265]\n";

#[test]
fn robots_driven_head_on_count_their_collision_and_touch() {
    let dir = scratch("contacts-head-on");
    let mcap = dir.join("head-on.mcap");
    let (report, s) = run_with(
        &dir,
        "head-on",
        HEAD_ON,
        &["--record", mcap.to_str().unwrap()],
    );
    let total = s["collisions"]
        .as_u64()
        .expect("collisions in summary.json");
    assert!(total >= 1, "no collision counted: {s:#}");
    for r in robots(&s) {
        // One pair: each robot took part in every start.
        assert_eq!(r["collisions"].as_u64(), Some(total), "{r}");
        assert_eq!(r["min_clearance_m"].as_f64(), Some(0.0), "{r}");
        assert_eq!(r["done"], false, "{r}");
    }
    assert!(
        report.contains(&format!("collisions {total}")),
        "the report does not show the collisions:\n{report}"
    );
    // The recording's last status (the final state) says the same.
    let last = last_status(&mcap);
    assert_eq!(last.collisions, total);
    assert_eq!(last.robots.len(), 2);
    for (collisions, clearance) in last.robots {
        assert_eq!((collisions, clearance), (total, Some(0.0)));
    }
}

/// What the test reads of a `/robots/status` message: the collisions in all, and each robot's
/// collisions and smallest clearance.
struct Status {
    collisions: u64,
    robots: Vec<(u64, Option<f64>)>,
}

/// The last `/robots/status` message, decoded by field number (FleetStatus: 4 robots,
/// 5 collisions; RobotStatusView: 10 collisions, 11 min_clearance), its schema checked for
/// the names.
fn last_status(file: &Path) -> Status {
    let bytes = std::fs::read(file).unwrap();
    let last = mcap::MessageStream::new(&bytes)
        .expect("a valid MCAP file")
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/robots/status")
        .last()
        .expect("a /robots/status message");
    let schema = last.channel.schema.as_ref().expect("a schema");
    let names = String::from_utf8_lossy(&schema.data);
    assert!(
        names.contains("collisions") && names.contains("min_clearance"),
        "{names}"
    );
    let mut status = Status {
        collisions: 0,
        robots: Vec::new(),
    };
    for (field, value) in protobuf_fields(&last.data) {
        match (field, value) {
            (4, Field::Bytes(robot)) => {
                let mut r = (0, None);
                for (field, value) in protobuf_fields(robot) {
                    match (field, value) {
                        (10, Field::Varint(n)) => r.0 = n,
                        (11, Field::Fixed64(bits)) => r.1 = Some(f64::from_bits(bits)),
                        _ => {}
                    }
                }
                status.robots.push(r);
            }
            (5, Field::Varint(n)) => status.collisions = n,
            _ => {}
        }
    }
    status
}

enum Field<'a> {
    Varint(u64),
    Fixed64(u64),
    Bytes(&'a [u8]),
    Fixed32,
}

/// A message's top-level fields (protobuf wire format).
fn protobuf_fields(mut b: &[u8]) -> Vec<(u64, Field<'_>)> {
    fn varint(b: &mut &[u8]) -> u64 {
        let mut v = 0;
        for shift in (0..64).step_by(7) {
            let byte = b[0];
            *b = &b[1..];
            v |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                break;
            }
        }
        v
    }
    let mut fields = Vec::new();
    while !b.is_empty() {
        let key = varint(&mut b);
        let value = match key & 7 {
            0 => Field::Varint(varint(&mut b)),
            1 => {
                let (v, rest) = b.split_at(8);
                b = rest;
                Field::Fixed64(u64::from_le_bytes(v.try_into().unwrap()))
            }
            2 => {
                let n = varint(&mut b) as usize;
                let (v, rest) = b.split_at(n);
                b = rest;
                Field::Bytes(v)
            }
            5 => {
                b = &b[4..];
                Field::Fixed32
            }
            w => panic!("wire type {w} in a status message"),
        };
        fields.push((key >> 3, value));
    }
    fields
}

/// Two robots 20 m apart on the x axis, both parking 2 m further along +x: they never come
/// closer than 20 m less a footprint's length (0.40 m by default).
const FAR_APART: &str = "[scenario]\nname = \"far-apart\"\nduration = 15.0\n\
    [world]\nsize = [40.0, 10.0]\n\
    [[robots]]\nstart = [-10.0, 0.0, 0.0]\npark = [-8.0, 0.0, 0.0]\n\
    [[robots]]\nstart = [10.0, 0.0, 0.0]\npark = [12.0, 0.0, 0.0]\n";

#[test]
fn robots_far_apart_count_none_and_keep_their_clearance() {
    let dir = scratch("contacts-far-apart");
    let (report, s) = run(&dir, "far-apart", FAR_APART);
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert_eq!(s["all_done"], true, "{s:#}");
    for r in robots(&s) {
        assert_eq!(r["collisions"], 0, "{r}");
        let c = r["min_clearance_m"].as_f64().expect("a clearance");
        assert!(
            (c - 19.6).abs() < 0.02,
            "clearance {c}, expected ≈ 19.6: {r}"
        );
    }
    assert!(
        report.contains("collisions 0"),
        "the report does not show the collisions:\n{report}"
    );
}

#[test]
fn a_robot_alone_has_no_clearance() {
    let dir = scratch("contacts-alone");
    let (_, s) = run(
        &dir,
        "alone",
        "[scenario]\nduration = 5.0\n[world]\nsize = [10.0, 10.0]\n\
         [[robots]]\nstart = [-4.0, 0.0, 3.14159265]\npark = [-4.0, 0.0, 0.0]\n",
    );
    assert_eq!(s["collisions"], 0);
    let r = &robots(&s)[0];
    assert_eq!(r["collisions"], 0, "{r}");
    assert!(r.get("min_clearance_m").is_none(), "{r}");
}
