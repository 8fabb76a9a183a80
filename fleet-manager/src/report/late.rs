//! The report's lines that say where realtime went wrong: the first and the last deadline
//! miss and sim overrun (`summary.json`'s `first_deadline_miss` … `last_sim_overrun`).

use std::fmt::Write;

use fleet_protocol::results::{DeadlineMiss, SimOverrun, Summary};

use crate::escape::escaped;

/// A line per kind the run had, e.g. `  first deadline miss at t = 2.80 s (tick 140, group
/// "fleet", epoch 1); last at t = 2.94 s (tick 147, group "fleet", epoch 1)`.
pub fn late_lines(out: &mut String, s: &Summary) {
    first_and_last(
        out,
        "deadline miss",
        &s.first_deadline_miss,
        &s.last_deadline_miss,
        miss,
    );
    first_and_last(
        out,
        "sim overrun",
        &s.first_sim_overrun,
        &s.last_sim_overrun,
        overrun,
    );
}

/// `  first WHAT …; last …`, if the run had one (the last is the first if none is given).
fn first_and_last<T>(
    out: &mut String,
    what: &str,
    first: &Option<T>,
    last: &Option<T>,
    show: fn(&T) -> String,
) {
    if let Some(first) = first {
        let last = last.as_ref().unwrap_or(first);
        let _ = writeln!(out, "  first {what} {}; last {}", show(first), show(last));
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
        let mut s = crate::report::empty_summary();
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
