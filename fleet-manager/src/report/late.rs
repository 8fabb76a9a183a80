//! The report's lines that say where realtime went wrong: the first and the last deadline
//! miss and sim overrun (`summary.json`'s `first_deadline_miss` … `last_sim_overrun`).

use std::fmt::Write;

use fleet_protocol::results::{DeadlineMiss, SimOverrun, Summary};

use crate::escape::escaped;

/// A line per kind the run had, e.g. `  first deadline miss at t = 2.80 s (tick 140, group
/// "fleet", epoch 1); last at t = 2.94 s (tick 147, group "fleet", epoch 1)`.
pub fn late_lines(out: &mut String, s: &Summary) {
    if let Some(first) = &s.first_deadline_miss {
        let last = s.last_deadline_miss.as_ref().unwrap_or(first);
        let _ = writeln!(
            out,
            "  first deadline miss {}; last {}",
            miss(first),
            miss(last)
        );
    }
    if let Some(first) = &s.first_sim_overrun {
        let last = s.last_sim_overrun.as_ref().unwrap_or(first);
        let _ = writeln!(
            out,
            "  first sim overrun {}; last {}",
            overrun(first),
            overrun(last)
        );
    }
}

fn miss(m: &DeadlineMiss) -> String {
    let swap = match (m.taking_over, m.swapping_to) {
        (true, _) => ", taking over".to_owned(),
        (false, Some(e)) => format!(", swapping to {e}"),
        (false, None) => String::new(),
    };
    format!(
        "at t = {:.2} s (tick {}, group \"{}\", epoch {}{swap})",
        m.at_s,
        m.tick,
        escaped(&m.group),
        m.epoch
    )
}

fn overrun(o: &SimOverrun) -> String {
    format!(
        "at t = {:.2} s (tick {}: {:.1} ms of work, ended {:.1} ms into the next tick)",
        o.at_s,
        o.tick,
        o.tick_us / 1e3,
        o.late_us / 1e3
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misses_and_overruns_are_located_and_a_run_without_says_nothing() {
        let mut s: Summary = serde_json::from_value(serde_json::json!({
            "scenario": "t", "robots": 0, "mode": "realtime", "physics_hz": 200,
            "control_hz": 50, "ticks": 0, "sim_time_s": 0.0, "wall_time_s": 0.0,
            "realtime_factor": 0.0, "deadline_misses": 0, "sim_overruns": 0,
            "watchdog_stops": 0, "commands_rejected": 0, "commands_clamped": 0,
            "samples_ignored": {"schema": 0, "robot_count": 0, "tick": 0, "epoch": 0},
            "swaps": [], "round_trip_us": {"p50": 0.0, "p99": 0.0, "max": 0.0},
            "tick_jitter_us": {"p50": 0.0, "p99": 0.0, "max": 0.0}, "all_done": true,
            "ended_by": "duration", "per_robot": []
        }))
        .unwrap();
        let mut out = String::new();
        late_lines(&mut out, &s);
        assert_eq!(out, "");
        s.first_deadline_miss = Some(DeadlineMiss {
            tick: 100,
            at_s: 2.0,
            group: "away".into(),
            epoch: 3,
            taking_over: true,
            swapping_to: None,
            waited_us: 19_500.0,
        });
        s.last_sim_overrun = Some(SimOverrun {
            tick: 7,
            at_s: 0.14,
            tick_us: 25_300.0,
            late_us: 5_100.0,
        });
        s.first_sim_overrun = s.last_sim_overrun.clone();
        late_lines(&mut out, &s);
        assert!(
            out.contains("first deadline miss at t = 2.00 s (tick 100, group \"away\", epoch 3, taking over); last at t = 2.00 s"),
            "{out}"
        );
        assert!(
            out.contains("first sim overrun at t = 0.14 s (tick 7: 25.3 ms of work, ended 5.1 ms into the next tick)"),
            "{out}"
        );
    }
}
