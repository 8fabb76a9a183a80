use std::path::{Path, PathBuf};

use super::*;
use crate::scenario::{load, parse, Mode, Overrides};

/// Resolving the frozen text gives back the same scenario. The frozen file lists every robot,
/// so only where it came from (`source`) and how many were listed (`explicit_robots`) differ.
fn assert_round_trip(s: &ResolvedScenario, what: &str) {
    let text = to_toml(s).unwrap_or_else(|e| panic!("{what}: cannot freeze: {e}"));
    assert!(text.starts_with(HEADER), "{what}: {text}");
    let again = parse(&text, "frozen.toml", "frozen", &Overrides::default())
        .unwrap_or_else(|e| panic!("{what}: the frozen form is refused: {e}\n{text}"));
    assert_eq!(again.explicit_robots, again.robots.len());
    let normal = |s: &ResolvedScenario| ResolvedScenario {
        source: None,
        explicit_robots: 0,
        ..s.clone()
    };
    assert!(
        normal(&again) == normal(s),
        "{what}: the frozen form resolves differently\n{text}"
    );
    // Bit for bit: -0.0 == 0.0 as numbers, but a heading's sign of zero changes atan2.
    for (a, b) in s.robots.iter().zip(&again.robots) {
        for (x, y) in a.start.to_array().iter().zip(b.start.to_array()) {
            assert_eq!(x.to_bits(), y.to_bits(), "{what}: robot {}", a.id);
        }
    }
    // Frozen once more, the text is the same.
    let twice = to_toml(&ResolvedScenario {
        source: s.source.clone(),
        explicit_robots: s.explicit_robots,
        ..again
    })
    .unwrap();
    assert_eq!(text, twice, "{what}: freezing is not stable");
}

fn configs() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut files = Vec::new();
    for dir in [root.clone(), root.join("tests")] {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            if e.path().extension().is_some_and(|x| x == "toml") {
                files.push(e.path());
            }
        }
    }
    files.sort();
    files
}

#[test]
fn every_shipped_config_survives_freezing() {
    let mut resolved = 0;
    for path in configs() {
        let Ok(s) = load(&path, &Overrides::default()) else {
            continue; // configs/tests/bad-*.toml are meant to be refused
        };
        assert_round_trip(&s, &path.display().to_string());
        resolved += 1;
    }
    assert!(resolved >= 15, "only {resolved} configs resolved");
}

#[test]
fn command_line_overrides_are_frozen_in() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let overrides = Overrides {
        robots: Some(30),
        mode: Some(Mode::Realtime),
        sets: vec![
            "scenario.duration=12.5".into(),
            "controller.parking.k1=0.7".into(),
            "robot.v-max=0.45".into(),
        ],
        ..Default::default()
    };
    let s = load(&root.join("demo.toml"), &overrides).unwrap();
    assert_eq!(s.robots.len(), 30);
    assert_round_trip(&s, "demo with overrides");
    let frozen = parse(
        &to_toml(&s).unwrap(),
        "frozen.toml",
        "frozen",
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(frozen.timing.mode, Mode::Realtime);
    assert_eq!(frozen.duration, 12.5);
    assert_eq!(frozen.parking.k1, 0.7);
    assert_eq!(frozen.robots.len(), 30);
    assert!(frozen.robots.iter().all(|r| r.params.v_max == 0.45));
    // The big fleet too: every robot written out.
    let big = Overrides {
        robots: Some(20_000),
        ..Default::default()
    };
    let s = load(&root.join("stress.toml"), &big).unwrap();
    assert_round_trip(&s, "stress with 20,000 robots");
}

#[test]
fn awkward_floats_and_mixed_robots_round_trip_exactly() {
    let text = r#"
[scenario]
name = "awkward \u001b[31m name"
seed = 9223372036854775807
duration = 10.000000000000002
[world]
size = [20.0, 20.0]
friction = 0.30000000000000004
obstacles = [
  { box = { center = [5e-324, 8.4], size = [5.0, 1.0], angle = -0.0 } },
  { circle = { center = [-7.5, -8.5], radius = 0.7 } },
]
[robot]
mass = 12.345678901234567
[controller.tracking]
kp = [2.0000000000000004, 1e-300]
[[robots]]
start = [-0.0, 0.1, -0.0]
park = [2.0, 0.2, 3.141592653589793]
mass = 10.0
[[robots]]
start = [-4.0, 4.0, 0.0]
trajectory = { goal = [4.0, 4.0, 0.0], duration = 20.0 }
v-max = 0.3
[[robots]]
start = [-4.0, -4.0, 0.0]
path = { waypoints = [[0.0, -3.0], [4.0, -4.0]], tracker = "pure-pursuit" }
[[robots]]
start = [-4.0, 0.0, 0.0]
path = { waypoints = [[0.0, 1.0]], park = [4.0, 0.0, 1.0e-7] }
[fleet]
count = 5
spacing = 1.6
start-region = [-9.0, 5.5, 9.0, 9.0]
goal-region = [-9.0, -9.0, 9.0, -5.5]
[[events]]
at = 3.0
swap-controller = { set = { "controller.parking.k1" = 0.1, "controller.tracking.kp" = [3.0, 3.0] } }
[[events]]
at = 5.0
swap-controller = { set = {} }
"#;
    let s = parse(text, "awkward.toml", "awkward", &Overrides::default()).unwrap();
    assert_eq!(s.robots.len(), 9);
    assert_round_trip(&s, "awkward");
}

#[test]
fn toml_writes_floats_in_the_shortest_digits_that_round_trip() {
    for x in [
        0.1f64 + 0.2,
        1.0 / 3.0,
        5e-324,
        1e300,
        -0.0,
        0.5,
        -std::f64::consts::E,
        100.0,
    ] {
        let text = toml::to_string(&toml::toml! { v = x }).unwrap();
        let back: toml::Table = text.parse().unwrap();
        let y = back["v"].as_float().unwrap();
        assert_eq!(x.to_bits(), y.to_bits(), "{x} → {text}");
        // The shortest digits that round-trip (Rust's Display), written positionally.
        let written = text.trim().trim_start_matches("v = ");
        let display = format!("{x}");
        assert!(
            written == display || written == format!("{display}.0"),
            "{x}: {written}"
        );
    }
}
