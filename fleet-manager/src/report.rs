//! The short table `fleet run` prints at the end.

use std::fmt::Write;

use fleet_protocol::results::{RemoteResult, Summary};
use fleet_protocol::scenario::groups::list_ids;

use crate::escape::escaped;

mod late;

/// Robots listed one by one up to this fleet size; larger fleets get aggregates.
const LIST_UP_TO: usize = 12;

/// One row per controller group (only when the run has several): its robots, program,
/// epochs, misses, stops, restarts and tasks done; a remote group's program says where its
/// joins ran, and the run's refused joins follow the table.
fn groups_table(out: &mut String, s: &Summary) {
    if s.groups.len() < 2 {
        return;
    }
    // With tracking tasks in the run: the referee's RMS over each group's tracking robots.
    let tracks = s.tracking_rms_m.is_some();
    let _ = writeln!(
        out,
        "  {:<16}  {:<14}  {:<9}  {:>6}  {:>7}  {:>8}  {:>6}  {}program",
        "group",
        "robots",
        "epochs",
        "misses",
        "wd stop",
        "restarts",
        "done",
        if tracks { "track rms m  " } else { "" }
    );
    for g in &s.groups {
        let epochs: Vec<String> = g.epochs.iter().map(u32::to_string).collect();
        let mut program = g.program.as_ref().map_or("-".to_owned(), |p| p.to_string());
        if let Some(r) = &g.remote {
            program = format!("{program} {}", remote_cell(r));
        }
        let restarts = g.restarts.map_or("-".to_owned(), |n| n.to_string());
        let track = match (tracks, g.tracking_rms_m) {
            (false, _) => String::new(),
            (true, Some(e)) => format!("{e:>11.4}  "),
            (true, None) => format!("{:>11}  ", "-"),
        };
        let _ = writeln!(
            out,
            "  {:<16}  {:<14}  {:<9}  {:>6}  {:>7}  {:>8}  {:>6}  {}{}",
            escaped(&g.name),
            list_ids(&g.robots),
            epochs.join(","),
            g.deadline_misses,
            g.watchdog_stops,
            restarts,
            format!("{}/{}", g.tasks_done, g.robots.len()),
            track,
            escaped(&program)
        );
    }
    if let Some(n) = s.joins_refused.filter(|n| *n > 0) {
        let _ = writeln!(out, "  joins refused {n} (events.jsonl says why)");
    }
}

/// With `[noise]` on: which keys, and the commands its link dropped.
fn noise_line(s: &Summary) -> Option<String> {
    let noise = s.noise.as_ref()?;
    Some(format!(
        "  noise: {}   commands dropped {}",
        noise.summary(),
        s.commands_dropped.unwrap_or(0)
    ))
}

/// "(remote on hostA,hostB: 2 joins, 1 link lost)"
fn remote_cell(r: &RemoteResult) -> String {
    let mut hosts = r.hosts.clone();
    hosts.dedup();
    let on = if hosts.is_empty() {
        "never joined".to_owned()
    } else {
        format!("on {}", hosts.join(","))
    };
    let joins = if r.joins == 1 { "join" } else { "joins" };
    let lost = if r.links_lost == 1 { "link" } else { "links" };
    format!(
        "(remote {on}: {} {joins}, {} {lost} lost)",
        r.joins, r.links_lost
    )
}

pub fn render(s: &Summary) -> String {
    let mut out = String::new();
    let done = s.per_robot.iter().filter(|r| r.done).count();
    let _ = writeln!(
        out,
        "{}: {} robots, {}{} mode, {} Hz physics / {} Hz control — ended by {}",
        escaped(&s.scenario),
        s.robots,
        escaped(&s.mode),
        if s.pipeline { " (pipelined)" } else { "" },
        s.physics_hz,
        s.control_hz,
        s.ended_by
    );
    let _ = writeln!(
        out,
        "  {} ticks, {:.2} s simulated in {:.2} s ({:.1}× real time)",
        s.ticks, s.sim_time_s, s.wall_time_s, s.realtime_factor
    );
    let _ = writeln!(
        out,
        "  tasks done {done}/{}   deadline misses {}   watchdog stops {}   round trip p50 {:.1} µs  p99 {:.1} µs",
        s.robots, s.deadline_misses, s.watchdog_stops, s.round_trip_us.p50, s.round_trip_us.p99
    );
    let _ = writeln!(out, "{}", contacts_line(s));
    let _ = writeln!(
        out,
        "  per tick: sim p50 {:.1} µs  p99 {:.1} µs   controller p50 {:.1} µs  p99 {:.1} µs",
        s.sim_us.p50, s.sim_us.p99, s.controller_us.p50, s.controller_us.p99
    );
    if let Some(line) = noise_line(s) {
        let _ = writeln!(out, "{line}");
    }
    if let Some(restarts) = s.controller_restarts.filter(|n| *n > 0) {
        let _ = writeln!(
            out,
            "  controller restarts {restarts} (events.jsonl says why)"
        );
    }
    if let Some(line) = tracking_line(s) {
        let _ = writeln!(out, "{line}");
    }
    late::late_lines(&mut out, s);
    groups_table(&mut out, s);
    let tracks = s.tracking_rms_m.is_some();
    if s.per_robot.len() <= LIST_UP_TO {
        let _ = writeln!(
            out,
            "  {:>5}  {:<6}  {:>9}  {:>11}  {:>6}  {:>8}  {:>10}  {:>9}{}",
            "robot",
            "task",
            "pos err m",
            "head err rad",
            "done",
            "done at",
            "collisions",
            "clear m",
            if tracks { "  track rms m" } else { "" }
        );
        for r in &s.per_robot {
            let at = r.done_at_s.map_or("-".to_owned(), |t| format!("{t:.2} s"));
            let clear = r
                .min_clearance_m
                .map_or("-".to_owned(), |c| format!("{c:.3}"));
            let track = match (tracks, r.tracking_rms_m) {
                (false, _) => String::new(),
                (true, Some(e)) => format!("  {e:>11.4}"),
                (true, None) => format!("  {:>11}", "-"),
            };
            let _ = writeln!(
                out,
                "  {:>5}  {:<6}  {:>9.3}  {:>11.3}  {:>6}  {:>8}  {:>10}  {:>9}{}",
                r.id,
                escaped(&r.task),
                r.position_error_m,
                r.heading_error_rad,
                r.done,
                at,
                r.collisions,
                clear,
                track
            );
        }
    } else {
        let worst_pos = s
            .per_robot
            .iter()
            .map(|r| r.position_error_m)
            .fold(0.0, f64::max);
        let worst_head = s
            .per_robot
            .iter()
            .map(|r| r.heading_error_rad)
            .fold(0.0, f64::max);
        let _ = writeln!(
            out,
            "  worst position error {worst_pos:.3} m, worst heading error {worst_head:.3} rad"
        );
        let not_done: Vec<String> = s
            .per_robot
            .iter()
            .filter(|r| !r.done)
            .map(|r| r.id.to_string())
            .collect();
        if !not_done.is_empty() {
            let shown = not_done
                .iter()
                .take(20)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ");
            let more = if not_done.len() > 20 { ", …" } else { "" };
            let _ = writeln!(out, "  not done: {shown}{more}");
        }
    }
    if let Some(r) = &s.recording {
        let thinned = if r.ticks_dropped > 0 {
            format!(
                ", {} more not recorded (the recorder fell behind)",
                r.ticks_dropped
            )
        } else {
            String::new()
        };
        let every = if r.every > 1 {
            format!(" (every {})", r.every)
        } else {
            String::new()
        };
        let what = if r.mcap.is_some() {
            "recorded"
        } else {
            "sent live"
        };
        let _ = writeln!(out, "  {what} {} ticks{every}{thinned}", r.ticks_recorded);
        if let Some(file) = &r.mcap {
            let _ = writeln!(out, "  recording: {}", escaped(file));
        }
        if let Some(e) = &r.error {
            let _ = writeln!(out, "  recording failed: {}", escaped(e));
        }
    }
    out
}

/// "  tracking (referee) RMS 0.0035 m  max 0.0172 m (robot 2)": with tracking tasks only.
fn tracking_line(s: &Summary) -> Option<String> {
    let rms = s.tracking_rms_m?;
    let mut line = format!("  tracking (referee) RMS {rms:.4} m");
    let worst = s
        .per_robot
        .iter()
        .filter_map(|r| r.tracking_max_m.map(|m| (m, r.id)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((max, id)) = worst {
        let _ = write!(line, "  max {max:.4} m (robot {id})");
    }
    Some(line)
}

/// "  collisions 3 (4 robots in one)   smallest clearance 0.000 m (robot 7)"
fn contacts_line(s: &Summary) -> String {
    let involved = s.per_robot.iter().filter(|r| r.collisions > 0).count();
    let mut line = format!("  collisions {}", s.collisions);
    if involved > 0 {
        let robots = if involved == 1 { "robot" } else { "robots" };
        let _ = write!(line, " ({involved} {robots} in one)");
    }
    let closest = s
        .per_robot
        .iter()
        .filter_map(|r| r.min_clearance_m.map(|c| (c, r.id)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((c, id)) = closest {
        let _ = write!(line, "   smallest clearance {c:.3} m (robot {id})");
    }
    line
}

/// A summary of nothing: no robot, no tick (for the report's tests).
#[cfg(test)]
pub(crate) fn empty_summary() -> Summary {
    serde_json::from_value(serde_json::json!({
        "scenario": "t", "robots": 0, "mode": "realtime", "physics_hz": 200,
        "control_hz": 50, "ticks": 0, "sim_time_s": 0.0, "wall_time_s": 0.0,
        "realtime_factor": 0.0, "deadline_misses": 0, "sim_overruns": 0,
        "watchdog_stops": 0, "commands_rejected": 0, "commands_clamped": 0,
        "samples_ignored": {"schema": 0, "robot_count": 0, "tick": 0, "epoch": 0},
        "swaps": [], "round_trip_us": {"p50": 0.0, "p99": 0.0, "max": 0.0},
        "tick_jitter_us": {"p50": 0.0, "p99": 0.0, "max": 0.0}, "all_done": true,
        "ended_by": "duration", "per_robot": []
    }))
    .expect("a summary of nothing")
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_protocol::results::{GroupResult, RobotResult};

    fn robot(id: usize, task: &str, rms: Option<f64>, max: Option<f64>) -> RobotResult {
        serde_json::from_value(serde_json::json!({
            "id": id, "task": task, "start": [0.0, 0.0, 0.0], "goal": [0.0, 0.0, 0.0],
            "final": [0.0, 0.0, 0.0], "position_error_m": 0.0, "heading_error_rad": 0.0,
            "done": true, "tracking_rms_m": rms, "tracking_max_m": max
        }))
        .unwrap()
    }

    /// The referee's tracking: a line, a column per robot and per group, only with tracking
    /// tasks; the worst robot named.
    #[test]
    fn tracking_shows_only_with_tracking_tasks_and_names_the_worst_robot() {
        let mut s = empty_summary();
        s.per_robot = vec![
            robot(0, "park", None, None),
            robot(1, "path", Some(0.002), Some(0.01)),
        ];
        let plain = render(&s);
        assert!(
            !plain.contains("tracking") && !plain.contains("track rms"),
            "{plain}"
        );
        s.tracking_rms_m = Some(0.0014);
        s.tracking_max_m = Some(0.01);
        s.groups = ["a", "b"]
            .iter()
            .enumerate()
            .map(|(i, name)| GroupResult {
                name: (*name).into(),
                robots: vec![i],
                tracking_rms_m: (i == 1).then_some(0.002),
                ..Default::default()
            })
            .collect();
        let text = render(&s);
        assert!(
            text.contains("tracking (referee) RMS 0.0014 m  max 0.0100 m (robot 1)"),
            "{text}"
        );
        assert_eq!(text.matches("track rms m").count(), 2, "{text}");
        assert!(text.contains("     0.0020"), "{text}");
    }

    #[test]
    fn a_remote_groups_row_says_where_it_ran_and_how_often_it_joined() {
        let r = RemoteResult {
            joins: 2,
            links_lost: 1,
            hosts: vec!["pi".into(), "pi".into()],
        };
        assert_eq!(remote_cell(&r), "(remote on pi: 2 joins, 1 link lost)");
        assert_eq!(
            remote_cell(&RemoteResult::default()),
            "(remote never joined: 0 joins, 0 links lost)"
        );
    }
}
