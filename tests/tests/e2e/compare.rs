//! `fleet compare`: the demo run twice (its default parking gain and k1 = 1.0), compared —
//! the table's values are each summary's, the differences and verdicts follow them,
//! compare.csv holds the same rows and the same bytes every time, compare.png is a picture of
//! the expected size; and bad input (one folder, a folder that is no run, one that does not
//! exist) exits 2 naming it, writing nothing.

use std::path::{Path, PathBuf};
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(120);
/// fleet-manager's plot::COMPARE_SIZE.
const PICTURE: (u32, u32) = (1800, 900);
const METRICS: [&str; 8] = [
    "all_done",
    "done",
    "makespan_s",
    "position_error_mean_m",
    "position_error_max_m",
    "tracking_rms_m",
    "collisions",
    "min_clearance_m",
];

fn demo_run(out: &Path, sets: &[&str]) {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("demo.toml"))
        .arg("--no-plot")
        .arg("--out")
        .arg(out);
    for set in sets {
        cmd.args(["--set", set]);
    }
    run_to_success(cmd, &format!("demo {sets:?}"), LIMIT);
}

fn compare(args: &[&Path]) -> (i32, String, String) {
    let mut cmd = fleet();
    cmd.arg("compare").args(args);
    let out = run_with_watchdog(cmd, LIMIT);
    (code(out.status), text(&out.stdout), text(&out.stderr))
}

/// Each metric of a summary.json as the referee's numbers give it (None: does not apply).
fn metrics(summary: &serde_json::Value) -> Vec<Option<f64>> {
    let robots = summary["per_robot"].as_array().unwrap();
    let f = |r: &serde_json::Value, k: &str| r[k].as_f64();
    let errors: Vec<f64> = robots
        .iter()
        .map(|r| f(r, "position_error_m").unwrap())
        .collect();
    let done = robots.iter().filter(|r| r["done"] == true).count() as f64;
    let min = |v: Vec<f64>| v.into_iter().reduce(f64::min);
    let max = |v: Vec<f64>| v.into_iter().reduce(f64::max);
    vec![
        Some(if summary["all_done"] == true {
            1.0
        } else {
            0.0
        }),
        Some(done),
        max(robots.iter().filter_map(|r| f(r, "done_at_s")).collect()),
        Some(errors.iter().sum::<f64>() / errors.len() as f64),
        max(errors),
        summary["tracking_rms_m"].as_f64(),
        summary["collisions"].as_f64(),
        min(robots
            .iter()
            .filter_map(|r| f(r, "min_clearance_m"))
            .collect()),
    ]
}

/// A table cell as a number ("true"/"false" as 1/0), None for "—".
fn number(cell: &str) -> Option<f64> {
    match cell {
        "—" => None,
        "true" => Some(1.0),
        "false" => Some(0.0),
        c => Some(c.parse().unwrap_or_else(|_| panic!("not a number: {c:?}"))),
    }
}

/// The table's row of `metric`: its cells (split on runs of two spaces or more).
fn row<'a>(stdout: &'a str, metric: &str) -> Vec<&'a str> {
    let line = stdout
        .lines()
        .find(|l| l.split_whitespace().next() == Some(metric))
        .unwrap_or_else(|| panic!("no row {metric}:\n{stdout}"));
    line.split("  ")
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .collect()
}

#[test]
fn two_runs_are_compared_in_a_table_a_csv_and_a_picture() {
    let dir = scratch("compare");
    let (base, k1, out) = (dir.join("base"), dir.join("k1"), dir.join("cmp"));
    demo_run(&base, &[]);
    demo_run(&k1, &["controller.parking.k1=1.0"]);
    let (code, stdout, stderr) = compare(&[&base, &k1, Path::new("--out"), &out]);
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");

    let a = metrics(&read_json(&base.join("summary.json")));
    let b = metrics(&read_json(&k1.join("summary.json")));
    assert_ne!(a, b, "the gain changed the run");
    let header = stdout
        .lines()
        .find(|l| l.starts_with("metric"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert_eq!(
        header.split_whitespace().collect::<Vec<_>>(),
        ["metric", "base", "k1", "k1", "−", "base"]
    );
    let mut differences = 0;
    for (k, metric) in METRICS.iter().enumerate() {
        let cells = row(&stdout, metric);
        assert_eq!(number(cells[1]), a[k], "{metric}: {cells:?}");
        assert_eq!(number(cells[2]), b[k], "{metric}: {cells:?}");
        match (a[k], b[k]) {
            (Some(x), Some(y)) => {
                let (d, verdict) = cells[3].split_once(' ').unwrap();
                let d: f64 = d.parse().unwrap();
                assert!((d - (y - x)).abs() < 1e-12, "{metric}: {cells:?}");
                let lower_is_better = !matches!(*metric, "all_done" | "done" | "min_clearance_m");
                let expect = if d == 0.0 {
                    "same"
                } else if (d < 0.0) == lower_is_better {
                    "better"
                } else {
                    "worse"
                };
                assert_eq!(verdict, expect, "{metric}: {cells:?}");
                differences += usize::from(d != 0.0);
            }
            _ => assert_eq!(cells[3], "—", "{metric}: {cells:?}"),
        }
    }
    assert!(differences > 0, "{stdout}");
    assert_eq!(row(&stdout, "tracking_rms_m")[1..], ["—", "—", "—"]);

    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "metric,base,k1,k1 - base,k1 vs base");
    assert_eq!(lines.len(), 1 + METRICS.len(), "{csv}");
    for (k, metric) in METRICS.iter().enumerate() {
        let fields: Vec<&str> = lines[k + 1].split(',').collect();
        assert_eq!(fields[0], *metric);
        let cell = |f: &str| if f.is_empty() { None } else { number(f) };
        assert_eq!((cell(fields[1]), cell(fields[2])), (a[k], b[k]), "{csv}");
        // The terminal's difference and verdict (without its "+"), or "—" for none.
        let terminal = row(&stdout, metric)[3];
        if fields[3].is_empty() {
            assert_eq!((terminal, fields[4]), ("—", ""), "{csv}");
        } else {
            let both = format!("{} {}", fields[3], fields[4]);
            assert_eq!(terminal.trim_start_matches('+'), both, "{csv}");
        }
    }

    let png = out.join("compare.png");
    assert!(stdout.contains(png.to_str().unwrap()), "{stdout}");
    let (w, h, colours) = decode(&png);
    assert_eq!((w, h), PICTURE);
    assert!(
        colours.len() > 100,
        "{} colours: a picture, not a blank",
        colours.len()
    );
    // Each run in its own colour (the first two of the palette: blue, orange).
    for run in [[31, 119, 180], [255, 127, 14]] {
        assert!(colours.contains(&run), "no pixel of {run:?}");
    }

    // The same runs give the same bytes; with the default folder under the current one.
    let (code, _, stderr) = compare(&[&base, &k1, Path::new("--out"), &dir.join("again")]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(
        std::fs::read(dir.join("again/compare.csv")).unwrap(),
        csv.as_bytes()
    );
    let mut cmd = fleet();
    cmd.current_dir(&dir).args(["compare", "base", "k1"]);
    let output = run_with_watchdog(cmd, LIMIT);
    assert_eq!(code_of(&output), 0, "{}", text(&output.stderr));
    let default = dir.join("runs/compare-base-vs-k1");
    assert_eq!(
        std::fs::read(default.join("compare.csv")).unwrap(),
        csv.as_bytes()
    );
    assert!(default.join("compare.png").is_file());

    // Without a trajectories.csv: the table and compare.csv, no picture, and fleet says so.
    std::fs::remove_file(k1.join("trajectories.csv")).unwrap();
    let (code, stdout, stderr) = compare(&[&base, &k1, Path::new("--out"), &dir.join("no-csv")]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("no compare.png") && stdout.contains("k1"),
        "{stdout}"
    );
    assert!(dir.join("no-csv/compare.csv").is_file());
    assert!(!dir.join("no-csv/compare.png").exists());
}

fn code_of(output: &std::process::Output) -> i32 {
    code(output.status)
}

/// Decodes a PNG: its width, height and its colours (RGB).
fn decode(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    pixels.truncate(info.buffer_size());
    let mut colours: Vec<[u8; 3]> = pixels
        .chunks(info.color_type.samples())
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    colours.sort_unstable();
    colours.dedup();
    (info.width, info.height, colours)
}

#[test]
fn a_folder_that_is_no_finished_run_exits_2_naming_it_and_nothing_is_written() {
    let dir = scratch("compare-bad");
    let run = dir.join("run");
    demo_run(&run, &["scenario.duration=1"]);
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let missing: PathBuf = dir.join("no-such-run");
    let out = dir.join("cmp");
    let out_flag = Path::new("--out");
    let uncollected = dir.join("uncollected");
    std::fs::create_dir_all(&uncollected).unwrap();
    std::fs::write(uncollected.join("study.json"), "{}").unwrap();
    let file = run.join("summary.json");
    for (args, says) in [
        (vec![&run, out_flag, &out], "2 values"),
        (
            vec![&run, &uncollected, out_flag, &out],
            "without its study.csv",
        ),
        (vec![&run, &file, out_flag, &out], "is not a folder"),
        (vec![&run, &empty, out_flag, &out], "empty"),
        (vec![&empty, &run, out_flag, &out], "summary.json"),
        (vec![&run, &missing, out_flag, &out], "no such folder"),
    ] {
        let (code, stdout, stderr) = compare(&args);
        assert_eq!(code, 2, "{args:?}\nstdout:\n{stdout}\nstderr:\n{stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?}: --out was made");
    }
    let (_, _, stderr) = compare(&[&run, &empty, out_flag, &out]);
    assert!(stderr.contains(empty.to_str().unwrap()), "{stderr}");

    // A summary of a run that did not finish is refused, naming why.
    let summary = std::fs::read_to_string(run.join("summary.json")).unwrap();
    let interrupted = dir.join("interrupted");
    std::fs::create_dir_all(&interrupted).unwrap();
    let ended = summary.replace(
        "\"ended_by\": \"duration\"",
        "\"ended_by\": \"interrupted\"",
    );
    assert_ne!(ended, summary, "{summary}");
    std::fs::write(interrupted.join("summary.json"), ended).unwrap();
    let (code, _, stderr) = compare(&[&run, &interrupted, out_flag, &out]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("interrupted is not a finished run")
            && stderr.contains("ended by interrupted"),
        "{stderr}"
    );
    assert!(!out.exists());
}

const STUDY_HEADER: &str = "run,controller.parking.k1,seed,status,why,all_done,done,makespan_s,\
    position_error_mean_m,position_error_max_m,tracking_rms_m,collisions,min_clearance_m\n";

#[test]
fn two_studies_are_compared_cell_by_cell_by_their_means() {
    let dir = scratch("compare-studies");
    let (a, b, out) = (dir.join("a"), dir.join("b"), dir.join("cmp"));
    for (study, rows) in [
        (
            &a,
            "k1-0.5/s1,0.5,1,finished,,true,36,27,0.04,0.05,,0,0.5\n\
             k1-0.5/s2,0.5,2,finished,,false,35,29,0.06,0.25,,2,0.25\n\
             k1-1/s1,1,1,finished,,true,36,24.5,0.04,0.05,,0,0.5\n",
        ),
        (
            &b,
            "k1-0.5/s1,0.5,1,finished,,true,36,26,0.04,0.05,,0,0.5\n\
             k1-0.5/s2,0.5,2,failed,\"ended by interrupted, at 3 s\",,,,,,,,\n",
        ),
    ] {
        std::fs::create_dir_all(study).unwrap();
        std::fs::write(study.join("study.csv"), format!("{STUDY_HEADER}{rows}")).unwrap();
    }
    let out_flag = Path::new("--out");
    let (code, stdout, stderr) = compare(&[&a, &b, out_flag, &out]);
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
    assert!(
        stdout.contains("controller.parking.k1=0.5 — a 2 of 2 runs finished; b 1 of 2"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "controller.parking.k1,metric,a,b,b - a,b vs a");
    assert_eq!(lines.len(), 1 + 2 * 9, "{csv}");
    assert_eq!(lines[1], "0.5,runs_finished,2,1,-1,");
    // a's cell 0.5: the mean over its two runs; b's: its one finished run.
    assert_eq!(lines[2], "0.5,all_done,0.5,1,0.5,better");
    // Their robots-done means differ: an earlier makespan is no verdict.
    assert_eq!(lines[4], "0.5,makespan_s,28,26,-2,");
    assert_eq!(lines[8], "0.5,collisions,1,0,-1,better");
    assert_eq!(lines[10], "1,runs_finished,1,,,");
    assert!(!out.join("compare.png").exists());

    // Studies that vary other settings, or a study beside a run folder: exit 2, nothing made.
    let c = dir.join("c");
    std::fs::create_dir_all(&c).unwrap();
    let other = STUDY_HEADER.replace("controller.parking.k1", "controller.parking.k2");
    std::fs::write(
        c.join("study.csv"),
        format!("{other}x,1,1,finished,,true,36,27,0.04,0.05,,0,0.5\n"),
    )
    .unwrap();
    let never = dir.join("never");
    let (code, _, stderr) = compare(&[&a, &c, out_flag, &never]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("controller.parking.k2") && stderr.contains("same settings"),
        "{stderr}"
    );
    let run = dir.join("run");
    std::fs::create_dir_all(&run).unwrap();
    let (code, _, stderr) = compare(&[&a, &run, out_flag, &never]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("is a study"), "{stderr}");
    std::fs::write(b.join("study.csv"), "run,seed\n").unwrap();
    let (code, _, stderr) = compare(&[&a, &b, out_flag, &never]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("study.csv") && stderr.contains("status"),
        "{stderr}"
    );
    assert!(!never.exists());
}
