//! The run's progress as it goes: one status line rewritten in place on a terminal, plain
//! periodic lines otherwise (logs, CI).

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use fleet_protocol::wire::RunStatus;

const PLAIN_INTERVAL: Duration = Duration::from_secs(2);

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
        format!(
            "tick {:>7}  t {:>7.2}/{:.0} s  {:>6.1}× real time  done {}/{}  misses {}  watchdog {}",
            s.tick,
            s.sim_time,
            s.duration,
            s.realtime_factor,
            s.robots_done,
            s.robots_total,
            s.deadline_misses,
            s.watchdog_stops
        )
    }

    pub fn update(&mut self, s: &RunStatus) {
        let mut err = std::io::stderr();
        if self.terminal {
            let _ = write!(err, "\r\x1b[2K{}", Self::line(s));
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
