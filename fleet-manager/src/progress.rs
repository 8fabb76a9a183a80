//! The run's progress as it goes: one status line rewritten in place on a terminal, plain
//! periodic lines otherwise (logs, CI).

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use fleet_protocol::group_set::GroupSet;
use fleet_protocol::wire::RunStatus;

const PLAIN_INTERVAL: Duration = Duration::from_secs(2);
const BAR_WIDTH: usize = 20;

pub struct Progress {
    terminal: bool,
    last_plain: Option<Instant>,
    drawn: bool,
}

impl Default for Progress {
    fn default() -> Self {
        Self::new()
    }
}

impl Progress {
    pub fn new() -> Self {
        Self {
            terminal: std::io::stderr().is_terminal(),
            last_plain: None,
            drawn: false,
        }
    }

    pub fn line(s: &RunStatus) -> String {
        let mut line = format!(
            "tick {:>7}  t {:>7.2}/{:.0} s  {:>6.1}× real time  done {}/{}  misses {}  watchdog {}",
            s.tick,
            s.sim_time,
            s.duration,
            s.realtime_factor,
            s.robots_done,
            s.robots_total,
            s.deadline_misses,
            s.watchdog_stops
        );
        line.push_str(&Self::groups(s));
        line
    }

    /// With several groups: each group's epoch in charge, `!` after a group whose robots the
    /// watchdog holds, `~` after a detached one (`  epochs 1 5! 3~`).
    fn groups(s: &RunStatus) -> String {
        let n = (s.group_count as usize).min(s.active_epochs.len());
        if n < 2 {
            return String::new();
        }
        let (detached, watchdog) = (
            GroupSet::from_wire(s.detached_groups),
            GroupSet::from_wire(s.watchdog_groups),
        );
        let marks: Vec<String> = (0..n)
            .map(|g| {
                let mark = if detached.contains(g) {
                    "~"
                } else if watchdog.contains(g) {
                    "!"
                } else {
                    ""
                };
                format!("{}{mark}", s.active_epochs[g])
            })
            .collect();
        format!("  epochs {}", marks.join(" "))
    }

    /// `[#######-------------]  35%`: simulated time against the run's duration.
    pub fn bar(s: &RunStatus) -> String {
        let fraction = if s.duration > 0.0 {
            (s.sim_time / s.duration).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let filled = (fraction * BAR_WIDTH as f64).round() as usize;
        format!(
            "[{}{}] {:>3.0}%",
            "#".repeat(filled),
            "-".repeat(BAR_WIDTH - filled),
            fraction * 100.0
        )
    }

    pub fn update(&mut self, s: &RunStatus) {
        let mut err = std::io::stderr();
        if self.terminal {
            let _ = write!(err, "\r\x1b[2K{} {}", Self::bar(s), Self::line(s));
            let _ = err.flush();
            self.drawn = true;
        } else if self
            .last_plain
            .is_none_or(|t| t.elapsed() >= PLAIN_INTERVAL)
        {
            self.last_plain = Some(Instant::now());
            let _ = writeln!(err, "{}", Self::line(s));
        }
    }

    /// Ends the status line so that what follows starts on a fresh line.
    pub fn finish(&mut self) {
        if self.drawn {
            let _ = writeln!(std::io::stderr());
            self.drawn = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(sim_time: f64, duration: f64) -> RunStatus {
        RunStatus {
            tick: 150,
            sim_time,
            duration,
            realtime_factor: 2.5,
            robots_done: 3,
            robots_total: 8,
            deadline_misses: 1,
            ..Default::default()
        }
    }

    #[test]
    fn several_groups_show_their_epochs_and_marks() {
        let mut s = status(1.0, 60.0);
        assert!(
            !Progress::line(&s).contains("epochs"),
            "one group: as before"
        );
        s.group_count = 3;
        s.active_epochs[..3].copy_from_slice(&[1, 5, 3]);
        s.watchdog_groups = 0b010;
        s.detached_groups = 0b100;
        assert!(
            Progress::line(&s).ends_with("  epochs 1 5! 3~"),
            "{}",
            Progress::line(&s)
        );
    }

    #[test]
    fn the_bar_fills_with_simulated_time() {
        assert_eq!(
            Progress::bar(&status(0.0, 60.0)),
            format!("[{}]   0%", "-".repeat(20))
        );
        assert_eq!(
            Progress::bar(&status(15.0, 60.0)),
            format!("[{}{}]  25%", "#".repeat(5), "-".repeat(15))
        );
        assert_eq!(
            Progress::bar(&status(99.0, 60.0)),
            format!("[{}] 100%", "#".repeat(20))
        );
    }

    #[test]
    fn the_line_says_time_speed_done_and_misses() {
        let line = Progress::line(&status(3.0, 60.0));
        for part in ["t    3.00/60 s", "2.5× real time", "done 3/8", "misses 1"] {
            assert!(line.contains(part), "{part:?} in {line:?}");
        }
    }
}
