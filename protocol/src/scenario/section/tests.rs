//! The sections' checks through the whole parse: each key of `[noise]` and `[sensors]` is
//! range-checked; noise is accepted when on, sensors refused; off is accepted and frozen only
//! when given; the start jitter is drawn once and survives freezing.

use super::keys::field_names;
use super::*;
use crate::scenario::{freeze, parse, Overrides, ResolvedScenario};

const BASE: &str = "[scenario]\nduration = 1.0\n[world]\nsize = [4.0, 4.0]\n\
                    [[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [1.0, 1.0, 0.0]\n";

fn resolve(extra: &str) -> Result<ResolvedScenario, ScenarioError> {
    parse(
        &format!("{BASE}{extra}"),
        "t.toml",
        "t",
        &Overrides::default(),
    )
}

/// The key and message of a refused scenario.
fn refused(extra: &str) -> (String, String) {
    match resolve(extra) {
        Err(ScenarioError::Invalid { key, message, .. }) => (key, message),
        other => panic!("{extra}: expected a refusal naming a key, got {other:?}"),
    }
}

fn assert_refused(extra: &str, key: &str, says: &str) {
    let (k, message) = refused(extra);
    assert_eq!(k, key, "{extra}: {message}");
    assert!(message.contains(says), "{extra}: {message}");
}

#[test]
fn every_noise_key_is_range_checked_then_accepted_when_on() {
    for name in field_names::<NoiseSection>() {
        let key = format!("noise.{name}");
        let integer = *name == "latency-ticks";
        let (huge, small) = if integer {
            ("100000", "1")
        } else {
            ("1e6", "0.01")
        };
        assert_refused(
            &format!("[noise]\n{name} = {huge}\n"),
            &key,
            "must be in [0, ",
        );
        if !integer {
            assert_refused(
                &format!("[noise]\n{name} = -0.5\n"),
                &key,
                "must be in [0, ",
            );
            assert_refused(&format!("[noise]\n{name} = nan\n"), &key, "got NaN");
        }
        let on = resolve(&format!("[noise]\n{name} = {small}\n"))
            .unwrap_or_else(|e| panic!("{name} = {small}: {e}"))
            .noise
            .unwrap();
        assert!(on.is_on(), "{name}");
        assert_eq!(on.on_keys(), [format!("{name} = {small}")]);
        assert_eq!(on.summary(), format!("{name} = {small}"));
    }
}

const TWO: &str = "[scenario]\nduration = 1.0\nseed = 3\n[world]\nsize = [10.0, 10.0]\n\
                   [[robots]]\nstart = [-2.0, 0.0, 0.0]\npark = [-2.0, 3.0, 0.0]\n\
                   [[robots]]\nstart = [2.0, 0.0, 0.0]\npark = [2.0, 3.0, 0.0]\n\
                   [fleet]\ncount = 4\nstart-region = [-4.0, -4.0, 4.0, -1.0]\n\
                   goal-region = [-4.0, 1.5, 4.0, 4.0]\n";

fn jittered(extra: &str) -> Result<ResolvedScenario, ScenarioError> {
    parse(
        &format!("{TWO}{extra}"),
        "t.toml",
        "t",
        &Overrides::default(),
    )
}

/// Every robot's start, listed and generated, is jittered once from the seed; the frozen form
/// writes the starts before the jitter and resolves to the same jittered starts.
#[test]
fn the_start_jitter_is_drawn_once_and_survives_freezing() {
    let plain = jittered("").unwrap();
    let jitter = "[noise]\nstart-position-sd = 0.05\nstart-heading-sd = 0.05\n";
    let s = jittered(jitter).unwrap();
    assert_eq!(s.robots.len(), 6);
    assert_eq!(
        s.nominal_starts,
        plain.robots.iter().map(|r| r.start).collect::<Vec<_>>()
    );
    for (j, p) in s.robots.iter().zip(&plain.robots) {
        assert_ne!(j.start, p.start, "robot {}", j.id);
        assert!((j.start.x - p.start.x).abs() < 0.3 && (j.start.theta - p.start.theta).abs() < 0.3);
    }
    assert_eq!(s, jittered(jitter).unwrap(), "the same seed, other starts");
    let reseeded = parse(
        &format!("{TWO}{jitter}").replace("seed = 3", "seed = 4"),
        "t.toml",
        "t",
        &Overrides::default(),
    )
    .unwrap();
    assert_ne!(s.robots[0].start, reseeded.robots[0].start);
    let text = freeze::to_toml(&s).unwrap();
    assert!(text.contains("start = [-2.0, 0.0, 0.0]"), "{text}");
    let again = parse(&text, "frozen.toml", "frozen", &Overrides::default()).unwrap();
    assert_eq!(again.robots, s.robots);
    assert_eq!(again.nominal_starts, s.nominal_starts);
    // Position noise alone moves no start.
    let measured = jittered("[noise]\nposition-sd = 0.05\n").unwrap();
    assert_eq!(measured.robots, plain.robots);
    assert!(measured.nominal_starts.is_empty());
}

/// A jitter that puts a start outside the arena or onto another robot is refused, naming the
/// robot and saying the jitter did it.
#[test]
fn a_start_the_jitter_breaks_is_refused_by_robot() {
    for sd in ["4.0", "1.5"] {
        let err = jittered(&format!("[noise]\nstart-position-sd = {sd}\n")).unwrap_err();
        let ScenarioError::Invalid { key, message, .. } = err else {
            panic!("{err}")
        };
        assert!(
            key.starts_with("robots[") && key.ends_with("].start"),
            "{key}"
        );
        assert!(message.contains("start-position-sd"), "{message}");
        assert!(
            message.contains("outside") || message.contains("overlaps"),
            "{message}"
        );
    }
}

#[test]
fn sensor_keys_are_range_checked() {
    let lidar = "sensors.lidar";
    for (extra, key, says) in [
        ("beams = 0", "beams", "must be in [1, 4096]"),
        ("beams = 5000", "beams", "must be in [1, 4096]"),
        ("fov = 0.0", "fov", "greater than zero"),
        ("fov = 7.0", "fov", "above the limit"),
        ("range = [5.0, 1.0]", "range", "min < max"),
        ("range = [-1.0, 5.0]", "range", "must be in [0, 1000]"),
        ("range = [0.1, 2000.0]", "range", "above the limit"),
        ("rate-hz = 0", "rate-hz", "must be in [1, 50]"),
        (
            "rate-hz = 7",
            "rate-hz",
            "does not divide timing.control-hz = 50",
        ),
        ("noise-sd = -1.0", "noise-sd", "must be in [0, 10]"),
        ("dropout = 1.5", "dropout", "must be in [0, 1]"),
    ] {
        assert_refused(
            &format!("[{lidar}]\n{extra}\n"),
            &format!("{lidar}.{key}"),
            says,
        );
    }
    let neighbours = "sensors.neighbours";
    for (extra, key, says) in [
        ("radius = 0.0", "radius", "greater than zero"),
        ("radius = 1e4", "radius", "above the limit"),
        ("max = 0", "max", "must be in [1, 256]"),
        ("noise-sd = 11.0", "noise-sd", "must be in [0, 10]"),
    ] {
        let given = format!("[{neighbours}]\n{extra}\n");
        assert_refused(&given, &format!("{neighbours}.{key}"), says);
    }
}

#[test]
fn a_sensor_turned_on_is_refused_by_name() {
    for (extra, key) in [
        ("[sensors.lidar]\nbeams = 32\n", "sensors.lidar.beams"),
        (
            "[sensors.neighbours]\nradius = 2.0\n",
            "sensors.neighbours.radius",
        ),
        (
            "[sensors.contact]\nenabled = true\n",
            "sensors.contact.enabled",
        ),
    ] {
        assert_refused(extra, key, "is not simulated in this release");
    }
    // As the issue's own example turns it on, from the command line.
    let overrides = Overrides {
        sets: vec!["sensors.lidar.beams=32".into()],
        ..Default::default()
    };
    match parse(BASE, "t.toml", "t", &overrides) {
        Err(ScenarioError::Invalid { key, message, .. }) => {
            assert_eq!(key, "sensors.lidar.beams");
            assert!(message.contains("the lidar is not simulated"), "{message}");
        }
        other => panic!("expected the lidar refused, got {other:?}"),
    }
}

#[test]
fn an_unknown_noise_or_sensor_key_is_refused() {
    for extra in [
        "[noise]\nposition-sigma = 0.1\n",
        "[sensors.lidar]\nrays = 8\n",
    ] {
        let e = resolve(extra).unwrap_err().to_string();
        assert!(e.contains("unknown field"), "{extra}: {e}");
    }
}

/// Off, with every key that can be given off given: accepted, and frozen back as given.
const OFF: &str = "[noise]\nposition-sd = 0.0\nlatency-ticks = 0\n\
                   [sensors.lidar]\nfov = 3.0\nrange = [0.2, 5.0]\nrate-hz = 10\n\
                   noise-sd = 0.1\ndropout = 0.01\n\
                   [sensors.neighbours]\nmax = 4\nline-of-sight = true\n\
                   [sensors.contact]\nenabled = false\n";

#[test]
fn off_is_accepted_and_freezes_round_trip() {
    let s = resolve(OFF).unwrap();
    assert_eq!(s.noise, Some(NoiseSection::default()));
    let sensors = s.sensors.unwrap();
    assert_eq!(sensors.lidar.unwrap().rate_hz, Some(10));
    assert_eq!(sensors.neighbours.unwrap().max, 4);
    let text = freeze::to_toml(&s).unwrap();
    for table in [
        "[noise]",
        "[sensors.lidar]",
        "[sensors.neighbours]",
        "[sensors.contact]",
    ] {
        assert!(text.contains(table), "{table} not frozen:\n{text}");
    }
    // Every key written out, the absent `beams` (off) still absent.
    assert!(text.contains("drop-probability = 0.0"), "{text}");
    assert!(!text.contains("beams"), "{text}");
    let again = parse(&text, "frozen.toml", "frozen", &Overrides::default()).unwrap();
    assert_eq!(again.noise, s.noise);
    assert_eq!(again.sensors, s.sensors);
    let twice = freeze::to_toml(&ResolvedScenario {
        source: s.source.clone(),
        explicit_robots: s.explicit_robots,
        ..again
    })
    .unwrap();
    assert_eq!(text, twice, "freezing is not stable");
}

#[test]
fn without_the_tables_nothing_is_frozen_or_described() {
    let s = resolve("").unwrap();
    assert_eq!((s.noise, s.sensors), (None, None));
    let text = freeze::to_toml(&s).unwrap();
    assert!(
        !text.contains("noise") && !text.contains("sensors"),
        "{text}"
    );
    let json = serde_json::to_string(&crate::description::describe(&s)).unwrap();
    assert!(
        !json.contains("noise") && !json.contains("sensors"),
        "{json}"
    );
}

#[test]
#[should_panic(expected = "is not a key of [noise]")]
fn an_error_cannot_name_a_key_the_section_lacks() {
    let c = Checker { origin: "t.toml" };
    let _ = Keys::<NoiseSection>::new(&c).key("position-sigma");
}
