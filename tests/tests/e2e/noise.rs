//! `[noise]` through the real binaries, in lockstep: drawn from the seed (the same seed gives
//! byte-identical trajectories, another seed others), a table of zeros is the run without it,
//! the controller sees the noisy state while the referee and the results keep the true one,
//! and dropped commands are counted and stopped by the watchdog's rule.

use std::path::{Path, PathBuf};
use std::time::Duration;

use fleet_tests::*;

/// Every key on.
const NOISE: &str = "[noise]\nposition-sd = 0.002\nheading-sd = 0.002\nvelocity-sd = 0.002\n\
                     yaw-rate-sd = 0.002\nwheel-speed-sd = 0.2\nmass-spread = 0.1\n\
                     wheel-radius-spread = 0.02\ngrip-spread = 0.1\ntorque-spread = 0.1\n\
                     latency-ticks = 1\ndrop-probability = 0.02\nstart-position-sd = 0.05\n\
                     start-heading-sd = 0.05\n";

/// Every key at 0.
const ZEROS: &str = "[noise]\nposition-sd = 0.0\nheading-sd = 0.0\nvelocity-sd = 0.0\n\
                     yaw-rate-sd = 0.0\nwheel-speed-sd = 0.0\nmass-spread = 0.0\n\
                     wheel-radius-spread = 0.0\ngrip-spread = 0.0\ntorque-spread = 0.0\n\
                     latency-ticks = 0\ndrop-probability = 0.0\nstart-position-sd = 0.0\n\
                     start-heading-sd = 0.0\n";

/// park-small with `extra` appended (and its duration set), written into `dir`.
fn scenario(dir: &Path, name: &str, duration: f64, extra: &str) -> PathBuf {
    let base = std::fs::read_to_string(config("tests/park-small.toml"))
        .unwrap()
        .replace("duration = 30.0", &format!("duration = {duration:?}"));
    write_scenario(dir, name, &format!("{base}\n{extra}"))
}

/// A lockstep `fleet run` of `scenario`: its trajectories.csv and summary.json.
fn run(dir: &Path, name: &str, scenario: &Path) -> (Vec<u8>, serde_json::Value) {
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(scenario)
        .args(["--mode", "lockstep", "--no-plot", "--out"])
        .arg(&out);
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{stdout}{}", text(&output.stderr));
    assert_nothing_left(&run_id(&stdout));
    (
        std::fs::read(out.join("trajectories.csv")).unwrap(),
        read_json(&out.join("summary.json")),
    )
}

/// The CSV's rows as numbers (empty cells NaN), without the header.
fn rows(csv: &[u8]) -> Vec<Vec<f64>> {
    text(csv)
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// The summary without what the wall clock decides (times, rates, percentiles of µs).
fn without_wall_clock(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| {
                !(k.ends_with("_us")
                    || k == "wall_time_s"
                    || k == "realtime_factor"
                    || k == "resources")
            });
            map.values_mut().for_each(without_wall_clock);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(without_wall_clock),
        _ => {}
    }
}

#[test]
fn noise_is_drawn_from_the_seed_and_a_table_of_zeros_is_no_noise() {
    let dir = scratch("noise-seed");
    let noisy = scenario(&dir, "noisy.toml", 30.0, NOISE);
    let text3 = std::fs::read_to_string(&noisy).unwrap();
    let reseeded = write_scenario(&dir, "seed4.toml", &text3.replace("seed = 3", "seed = 4"));
    let (a, sa) = run(&dir, "a", &noisy);
    let (b, _) = run(&dir, "b", &noisy);
    let (c, _) = run(&dir, "c", &reseeded);
    assert!(!a.is_empty());
    assert!(a == b, "the same seed with noise gave other trajectories");
    assert!(a != c, "another seed gave the same noisy trajectories");
    // The summary says which noise the run had.
    assert_eq!(sa["noise"]["wheel-speed-sd"], 0.2, "{sa:#}");
    assert_eq!(sa["noise"]["latency-ticks"], 1, "{sa:#}");
    assert!(sa["commands_dropped"].as_u64().unwrap() > 0, "{sa:#}");
    // The run's frozen scenario.toml runs it again exactly: its starts are written before the
    // jitter, which resolving it draws again, once.
    let (f, _) = run(&dir, "frozen", &dir.join("a").join("scenario.toml"));
    assert!(f == a, "the frozen scenario of a noisy run ran otherwise");
    // And it is not the run without noise.
    let plain = scenario(&dir, "plain.toml", 30.0, "");
    let (p, mut sp) = run(&dir, "plain", &plain);
    assert!(a != p, "noise changed nothing");
    // A table of zeros: the run without the table, byte for byte, and its summary but for
    // the wall clock, with no noise in it.
    let zeros = scenario(&dir, "zeros.toml", 30.0, ZEROS);
    let (z, mut sz) = run(&dir, "zeros", &zeros);
    assert!(z == p, "a [noise] table of zeros changed the trajectories");
    assert!(
        sz.get("noise").is_none() && sz.get("commands_dropped").is_none(),
        "{sz:#}"
    );
    without_wall_clock(&mut sz);
    without_wall_clock(&mut sp);
    assert_eq!(sz, sp);
}

/// Measurement noise only: tick 0's true state is the run's without noise (the starts are not
/// jittered), but the controller, which saw a noisy state, answered other commands. The
/// referee judges the true state: a controller claims done on what it sees, and the referee
/// disagrees with some claim; every robot it judged done is within the tolerance in truth;
/// the summary's final poses are the true ones (the CSV's last row, one tick of motion on).
#[test]
fn the_controller_sees_noise_while_the_referee_judges_the_true_state() {
    let dir = scratch("noise-measured");
    let measured = "[noise]\nposition-sd = 0.02\nheading-sd = 0.02\n";
    let (noisy, s) = run(&dir, "noisy", &scenario(&dir, "m.toml", 30.0, measured));
    let (plain, _) = run(&dir, "plain", &scenario(&dir, "p.toml", 30.0, ""));
    let (noisy, plain) = (rows(&noisy), rows(&plain));
    let robots = s["robots"].as_u64().unwrap() as usize;
    // Columns: t, robot, x, y, theta, v, omega, cmd_v, cmd_omega, …
    for r in 0..robots {
        assert_eq!(
            noisy[r][2..5],
            plain[r][2..5],
            "robot {r}: tick 0's true pose"
        );
    }
    let answered_otherwise = (0..robots).any(|r| noisy[r][7..9] != plain[r][7..9]);
    assert!(
        answered_otherwise,
        "the controller's commands did not change"
    );
    let per_robot = s["per_robot"].as_array().unwrap();
    let mut disputed = 0;
    for r in per_robot {
        let claimed = r["claimed_done_at_s"].as_f64();
        let done = r["done_at_s"].as_f64();
        if claimed.is_some_and(|c| done.is_none_or(|d| d > c + 0.021)) {
            disputed += 1;
        }
        if r["done"] == true {
            assert!(r["position_error_m"].as_f64().unwrap() <= 0.05, "{r:#}");
        }
    }
    assert!(
        disputed > 0,
        "no claim on the noisy state was disputed: {s:#}"
    );
    let dt = 0.02;
    let last = &noisy[noisy.len() - robots..];
    for (r, row) in last.iter().enumerate() {
        let pose = &per_robot[r]["final"];
        let (theta, v) = (row[4], row[5]);
        let ahead = [row[2] + v * theta.cos() * dt, row[3] + v * theta.sin() * dt];
        for k in 0..2 {
            let judged = pose[k].as_f64().unwrap();
            assert!(
                (judged - ahead[k]).abs() < 2e-3,
                "robot {r}: the summary's final pose {pose} is not the true one after {row:?}"
            );
        }
    }
    assert!(s.get("commands_dropped").is_some(), "{s:#}");
}

/// Every command dropped: no robot ever moves, each is stopped by the watchdog once (dropped
/// for longer than the command timeout), and every dropped command is counted. Latency: the
/// first commands applied are K ticks late.
#[test]
fn dropped_commands_are_counted_and_stopped_by_the_watchdog_latency_delays() {
    let dir = scratch("noise-drops");
    let all = "[noise]\ndrop-probability = 1.0\n";
    let (csv, s) = run(&dir, "dropped", &scenario(&dir, "d.toml", 2.0, all));
    let robots = s["robots"].as_u64().unwrap();
    let ticks = s["ticks"].as_u64().unwrap();
    assert_eq!(s["watchdog_stops"], robots, "{s:#}");
    let dropped = s["commands_dropped"].as_u64().unwrap();
    assert!(
        dropped >= robots * (ticks - 1) && dropped <= robots * (ticks + 1),
        "{dropped} dropped of {robots} robots × {ticks} ticks"
    );
    assert_eq!(s["all_done"], false);
    let rows = rows(&csv);
    for row in &rows {
        assert_eq!(
            (row[7], row[8]),
            (0.0, 0.0),
            "a dropped command was applied: {row:?}"
        );
    }
    for (r, robot) in s["per_robot"].as_array().unwrap().iter().enumerate() {
        let (start, end) = (&robot["start"], &robot["final"]);
        for k in 0..2 {
            let moved = (start[k].as_f64().unwrap() - end[k].as_f64().unwrap()).abs();
            assert!(
                moved < 1e-3,
                "robot {r} moved {moved} m with every command dropped"
            );
        }
    }
    // Latency 3: ticks 0–2 stand (nothing through yet), the commands come from tick 3 on.
    let late = "[noise]\nlatency-ticks = 3\n";
    let (csv, s) = run(&dir, "late", &scenario(&dir, "l.toml", 2.0, late));
    let robots = robots as usize;
    let rows = self::rows(&csv);
    let moving = |tick: usize| (0..robots).any(|r| rows[tick * robots + r][7] != 0.0);
    assert!(
        !moving(0) && !moving(1) && !moving(2),
        "commands applied before tick 3"
    );
    assert!(moving(3), "no command applied at tick 3");
    assert_eq!(s["commands_dropped"], 0, "{s:#}");
    assert_eq!(s["watchdog_stops"], 0, "{s:#}");
}
