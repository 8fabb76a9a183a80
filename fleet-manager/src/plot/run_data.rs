//! Reading a finished run's results folder into what the plots draw: the summary, each
//! robot's decimated path and reference, and the error over time.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::Path;

use anyhow::Result;
use fleet_protocol::results::Summary;
use fleet_protocol::scenario::limits::MAX_SUMMARY_BYTES;
use fleet_protocol::scenario::read::{open_regular, read_bounded, ReadError};

use super::bands::{band, Band};
use super::csv::Rows;
use super::decimate::Decimator;
use crate::commands::BadInput;

/// How much of the run to keep.
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    /// Points per series (a path, a reference, an error line, the bands) at most.
    pub points_per_series: usize,
    /// Path points over the whole fleet at most: a large fleet keeps fewer per robot.
    pub path_points: usize,
    /// Robots drawn as their own line in the error plot: every robot of a fleet this small,
    /// else the robots not done if there are no more than this many.
    pub error_lines: usize,
}

/// One robot's recorded motion, decimated.
#[derive(Debug, Clone, Default)]
pub struct Track {
    /// Positions from start to final pose.
    pub path: Vec<[f64; 2]>,
    /// Reference points, where it had one (tracking tasks).
    pub reference: Vec<[f64; 2]>,
    /// (time, error) when this robot has its own line in the error plot, else empty.
    pub errors: Vec<[f64; 2]>,
}

#[derive(Debug, Clone)]
pub struct RunData {
    pub summary: Summary,
    /// One per `summary.per_robot`, in its order.
    pub tracks: Vec<Track>,
    /// The fleet's error spread over time.
    pub bands: Vec<Band>,
    /// True when robots get their own error line (`Budget::error_lines`).
    pub every_robot_has_error_line: bool,
}

impl RunData {
    /// The ids of the robots whose task is not done.
    pub fn not_done(&self) -> Vec<usize> {
        self.summary
            .per_robot
            .iter()
            .filter(|r| !r.done)
            .map(|r| r.id)
            .collect()
    }
}

/// Reads `dir/summary.json` and `dir/trajectories.csv`. Bad input (exit 2): no such folder, a
/// missing or unreadable file, malformed CSV (the message gives the line), a robot in the CSV
/// that the summary does not have.
pub fn read_run(dir: &Path, budget: Budget) -> Result<RunData> {
    if !dir.is_dir() {
        return Err(BadInput(format!("{}: no such folder", dir.display())).into());
    }
    let summary = read_summary(&dir.join("summary.json"))?;
    let csv_path = dir.join("trajectories.csv");
    // A regular file only (a FIFO would block, a device stream without end): a regular
    // file's stream ends, so it is read as one however large.
    let file = open_regular(&csv_path).map_err(|e| {
        BadInput(match e {
            ReadError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound => format!(
                "{} has no trajectories.csv (was the run made with --record-every 0?)",
                dir.display()
            ),
            e => e.to_string(),
        })
    })?;
    let input = BufReader::with_capacity(1 << 20, file);
    read_tracks(summary, input, &csv_path.display().to_string(), budget)
}

fn read_summary(path: &Path) -> Result<Summary> {
    let text = read_bounded(path, MAX_SUMMARY_BYTES, "a summary").map_err(|e| {
        let dir = path.parent().unwrap_or(path).display();
        BadInput(match e {
            ReadError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound => {
                format!("{dir} has no summary.json: is it a run's results folder?")
            }
            e => e.to_string(),
        })
    })?;
    Summary::from_json(&text)
        .map_err(|e| BadInput(format!("{}: not a run summary: {e}", path.display())).into())
}

/// Streams the CSV into per-robot tracks and per-tick bands.
pub fn read_tracks(
    summary: Summary,
    input: impl BufRead,
    name: &str,
    budget: Budget,
) -> Result<RunData> {
    let robots = &summary.per_robot;
    let n = robots.len();
    let path_cap = (budget.path_points / n.max(1)).clamp(16, budget.points_per_series);
    let every_robot_has_error_line = n <= budget.error_lines;
    // The robots not done get their own line when they are few enough to tell apart; more,
    // and the bands say it.
    let failed = robots.iter().filter(|r| !r.done).count();
    let failed_have_lines = failed <= budget.error_lines;
    let mut paths = Vec::with_capacity(n);
    let mut references = Vec::with_capacity(n);
    let mut errors = Vec::with_capacity(n);
    for r in robots {
        paths.push(Decimator::new(path_cap));
        references.push(Decimator::new(path_cap));
        let own_line = every_robot_has_error_line || (!r.done && failed_have_lines);
        errors.push(own_line.then(|| Decimator::new(budget.points_per_series)));
    }
    // Ids are normally 0..n in order; anything else goes through a map.
    let by_id: HashMap<usize, usize> = robots
        .iter()
        .enumerate()
        .filter(|(i, r)| r.id != *i)
        .map(|(i, r)| (r.id, i))
        .collect();
    let index_of = |id: usize| match robots.get(id) {
        Some(r) if r.id == id => Some(id),
        _ => by_id.get(&id).copied(),
    };

    let mut rows = Rows::new(input, name)?;
    let mut bands = Decimator::new(budget.points_per_series);
    let mut tick_t = f64::NAN;
    let mut tick_errors: Vec<f64> = Vec::with_capacity(n);
    while let Some(row) = rows.next_row()? {
        if row.t != tick_t {
            if row.t < tick_t {
                return Err(BadInput(format!(
                    "{name} line {}: time {} is before the previous row's {tick_t} \
                     (rows must be in time order)",
                    rows.line(),
                    row.t
                ))
                .into());
            }
            bands.extend(band(tick_t, &mut tick_errors));
            tick_errors.clear();
            tick_t = row.t;
        }
        let Some(i) = index_of(row.robot) else {
            return Err(BadInput(format!(
                "{name} line {}: robot {} is not in summary.json ({} robots)",
                rows.line(),
                row.robot,
                n
            ))
            .into());
        };
        if !(row.x.is_finite() && row.y.is_finite()) {
            continue;
        }
        paths[i].push([row.x, row.y]);
        let error = match row.reference {
            Some(r) => {
                references[i].push(r);
                distance([row.x, row.y], r)
            }
            None => {
                let goal = robots[i].goal;
                distance([row.x, row.y], [goal[0], goal[1]])
            }
        };
        tick_errors.push(error);
        if let Some(e) = &mut errors[i] {
            e.push([row.t, error]);
        }
    }
    bands.extend(band(tick_t, &mut tick_errors));
    let tracks = paths
        .into_iter()
        .zip(references)
        .zip(errors)
        .map(|((path, reference), errors)| Track {
            path: path.finish(),
            reference: reference.finish(),
            errors: errors.map(Decimator::finish).unwrap_or_default(),
        })
        .collect();
    Ok(RunData {
        summary,
        tracks,
        bands: bands.finish(),
        every_robot_has_error_line,
    })
}

/// The distance between two points: `hypot` guards against overflow, which positions in
/// metres do not need, and is slower (it showed in profiles of reading 15 M rows).
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A summary of `robots` robots; robot i parks at goal (i, 0) unless listed in `failed`.
    pub(crate) fn summary(robots: usize, failed: &[usize]) -> Summary {
        let per_robot: Vec<String> = (0..robots)
            .map(|i| {
                format!(
                    r#"{{"id":{i},"task":"park","start":[0,0,0],"goal":[{i},0,0],"final":[{i},0,0],
                    "position_error_m":0,"heading_error_rad":0,"done":{}}}"#,
                    !failed.contains(&i)
                )
            })
            .collect();
        let p = r#"{"p50":0,"p99":0,"max":0}"#;
        serde_json::from_str(&format!(
            r#"{{"scenario":"test","robots":{robots},"mode":"lockstep","physics_hz":200,
            "control_hz":50,"ticks":0,"sim_time_s":1,"wall_time_s":1,"realtime_factor":1,
            "deadline_misses":0,"sim_overruns":0,"watchdog_stops":0,"commands_rejected":0,
            "commands_clamped":0,"samples_ignored":{{"schema":0,"robot_count":0,"tick":0,
            "epoch":0}},"swaps":[],"round_trip_us":{p},"tick_jitter_us":{p},"all_done":true,
            "ended_by":"all-done","per_robot":[{}]}}"#,
            per_robot.join(",")
        ))
        .unwrap()
    }

    const BUDGET: Budget = Budget {
        points_per_series: 100,
        path_points: 1_000,
        error_lines: 3,
    };
    const HEADER: &str = "t,robot,x,y,theta,v,omega,cmd_v,cmd_omega,ref_x,ref_y\n";

    fn read(summary: Summary, csv: &str) -> Result<RunData> {
        read_tracks(summary, csv.as_bytes(), "trajectories.csv", BUDGET)
    }

    #[test]
    fn the_error_is_to_the_reference_when_there_is_one_else_to_the_goal() {
        // Robot 1's goal is (1, 0).
        let csv = format!(
            "{HEADER}0,0,0,0,0,0,0,0,0,3,4\n0,1,1,2,0,0,0,0,0,,\n1,0,0,1,0,0,0,0,0,,\n1,1,1,0,0,0,0,0,0,,\n"
        );
        let run = read(summary(2, &[]), &csv).unwrap();
        assert_eq!(run.tracks[0].errors, vec![[0.0, 5.0], [1.0, 1.0]]);
        assert_eq!(run.tracks[1].errors, vec![[0.0, 2.0], [1.0, 0.0]]);
        assert_eq!(run.tracks[0].reference, vec![[3.0, 4.0]]);
        assert_eq!(run.tracks[0].path, vec![[0.0, 0.0], [0.0, 1.0]]);
        assert!(run.every_robot_has_error_line);
        let medians: Vec<(f64, f64, f64)> =
            run.bands.iter().map(|b| (b.t, b.median, b.max)).collect();
        assert_eq!(medians, vec![(0.0, 2.0, 5.0), (1.0, 0.0, 1.0)]);
    }

    #[test]
    fn a_long_large_run_is_decimated_to_the_budget_and_ends_at_the_final_pose() {
        let (robots, ticks) = (20, 5_000);
        let mut csv = String::from(HEADER);
        for k in 0..ticks {
            for i in 0..robots {
                csv.push_str(&format!("{}.000,{i},{k},{i},0,0,0,0,0,,\n", k));
            }
        }
        let run = read(summary(robots, &[4, 7]), &csv).unwrap();
        // 1,000 path points over 20 robots: 50 each.
        for (i, track) in run.tracks.iter().enumerate() {
            assert!(
                track.path.len() <= 50 && track.path.len() >= 25,
                "{}",
                track.path.len()
            );
            assert_eq!(track.path[0], [0.0, i as f64]);
            assert_eq!(*track.path.last().unwrap(), [(ticks - 1) as f64, i as f64]);
            assert!(track.reference.is_empty());
        }
        // Too many robots for a line each: only the failed ones get one.
        assert!(!run.every_robot_has_error_line);
        let with_line: Vec<usize> = (0..robots)
            .filter(|&i| !run.tracks[i].errors.is_empty())
            .collect();
        assert_eq!(with_line, vec![4, 7]);
        assert!(run.tracks[4].errors.len() <= 100);
        assert!(run.bands.len() <= 100 && run.bands.len() >= 50);
        let last = run.bands.last().unwrap();
        assert_eq!(last.t, (ticks - 1) as f64);
        // At tick k robot i is at (k, i), its goal at (i, 0).
        let k = last.t;
        let mut e: Vec<f64> = (0..robots)
            .map(|i| distance([k, i as f64], [i as f64, 0.0]))
            .collect();
        e.sort_by(f64::total_cmp);
        assert_eq!(last.max, e[robots - 1]);
        assert_eq!(last.median, e[robots / 2 - 1]);
    }

    #[test]
    fn robots_not_done_get_no_line_of_their_own_when_too_many() {
        let mut csv = String::from(HEADER);
        for i in 0..5 {
            csv.push_str(&format!("0,{i},0,0,0,0,0,0,0,,\n"));
        }
        // 5 robots, more than the 3 lines of the budget: only the failed ones have lines,
        // and only while they are no more than 3.
        let lines = |failed: &[usize]| {
            let run = read(summary(5, failed), &csv).unwrap();
            (0..5)
                .filter(|&i| !run.tracks[i].errors.is_empty())
                .collect::<Vec<_>>()
        };
        assert_eq!(lines(&[0, 3]), [0, 3]);
        assert_eq!(lines(&[0, 1, 3]), [0, 1, 3]);
        assert!(lines(&[0, 1, 2, 3]).is_empty());
    }

    #[test]
    fn a_robot_not_in_the_summary_is_named() {
        let csv = format!("{HEADER}0,0,0,0,0,0,0,0,0,,\n0,5,0,0,0,0,0,0,0,,\n");
        let e = read(summary(2, &[]), &csv).unwrap_err();
        assert!(e.is::<BadInput>());
        let m = format!("{e:#}");
        assert!(m.contains("robot 5") && m.contains("line 3"), "{m}");
    }

    #[test]
    fn rows_out_of_time_order_are_refused() {
        let csv = format!("{HEADER}1,0,0,0,0,0,0,0,0,,\n0.5,0,0,0,0,0,0,0,0,,\n");
        let m = format!("{:#}", read(summary(1, &[]), &csv).unwrap_err());
        assert!(m.contains("line 3") && m.contains("time order"), "{m}");
    }

    #[test]
    fn a_folder_without_the_files_is_bad_input_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("fleet-plot-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_run(&dir, BUDGET).unwrap_err();
        assert!(
            e.is::<BadInput>() && format!("{e}").contains("summary.json"),
            "{e}"
        );
        let text = serde_json::to_string(&summary(1, &[])).unwrap();
        std::fs::write(dir.join("summary.json"), text).unwrap();
        let e = read_run(&dir, BUDGET).unwrap_err();
        assert!(
            e.is::<BadInput>() && format!("{e}").contains("trajectories.csv"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
        let e = read_run(&dir, BUDGET).unwrap_err();
        assert!(
            e.is::<BadInput>() && format!("{e}").contains("no such folder"),
            "{e}"
        );
    }
}
