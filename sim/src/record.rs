//! What the sim records while it runs: `trajectories.csv`, and each robot's task: the
//! referee's verdicts, the controller's claims and its tracking statistics.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use fleet_protocol::wire::RobotState;

use crate::answer::Said;

/// `ref_x,ref_y`: the task's reference at the tick, as the sim publishes it (the referee's;
/// empty for a park task); `claimed_ref_x,claimed_ref_y`: the reference point the controller
/// says it tracks (empty when it says none).
pub const CSV_HEADER: &str =
    "t,robot,x,y,theta,v,omega,cmd_v,cmd_omega,ref_x,ref_y,claimed_ref_x,claimed_ref_y";

/// The command the sim applies to a robot, with the reference the controller claims to track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    pub v: f64,
    pub omega: f64,
    /// None when the robot has no reference (parking).
    pub reference: Option<[f64; 2]>,
}

impl Applied {
    pub const STOP: Applied = Applied {
        v: 0.0,
        omega: 0.0,
        reference: None,
    };
}

/// Writes one row per robot per recorded control tick. Numbers are printed with a fixed
/// precision, so lockstep runs with the same seed give byte-identical files.
pub struct TrajectoryCsv {
    out: BufWriter<File>,
    every: u64,
    /// Named in every write error (a full disk says which file).
    path: std::path::PathBuf,
}

impl TrajectoryCsv {
    /// `every` = record every K-th control tick; 0 turns recording off (returns `None`).
    pub fn create(path: &Path, every: u64) -> Result<Option<Self>> {
        if every == 0 {
            return Ok(None);
        }
        let file = fleet_protocol::results_file::create_result_file(path)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        writeln!(out, "{CSV_HEADER}")
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Some(Self {
            out,
            every,
            path: path.to_owned(),
        }))
    }

    pub fn record(
        &mut self,
        tick: u64,
        t: f64,
        states: &[RobotState],
        commands: &[Applied],
    ) -> Result<()> {
        if !tick.is_multiple_of(self.every) {
            return Ok(());
        }
        self.rows(t, states, commands)
            .with_context(|| format!("cannot write {}", self.path.display()))
    }

    fn rows(&mut self, t: f64, states: &[RobotState], commands: &[Applied]) -> std::io::Result<()> {
        for (i, (s, c)) in states.iter().zip(commands).enumerate() {
            write!(
                self.out,
                "{t:.3},{i},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},",
                s.x, s.y, s.theta, s.v, s.omega, c.v, c.omega
            )?;
            match s.reference() {
                Some(r) => write!(self.out, "{:.6},{:.6},", r.x, r.y)?,
                None => write!(self.out, ",,")?,
            }
            match c.reference {
                Some([x, y]) => writeln!(self.out, "{x:.6},{y:.6}")?,
                None => writeln!(self.out, ",")?,
            }
        }
        Ok(())
    }

    pub fn finish(mut self) -> Result<()> {
        let path = self.path.clone();
        self.out
            .flush()
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// Tracking statistics of one robot, from what its controller reported: its claims (the
/// referee's own measurement is [`crate::reference::TrackingError`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackingStats {
    pub sum_sq: f64,
    pub samples: u64,
    pub max: f64,
    pub reference_duration: f64,
    pub max_cmd_v: f64,
    pub max_cmd_omega: f64,
}

impl TrackingStats {
    pub fn rms(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            (self.sum_sq / self.samples as f64).sqrt()
        }
    }
}

/// Each robot's task as the referee judges it (when it last became done), the controller's own
/// claim beside it (its `task_status`, for the results only), and its tracking statistics.
pub struct TaskTracker {
    /// The referee's verdicts: when each robot last became done.
    done_at: Vec<Option<f64>>,
    /// The controller's claims: when it last said each robot was done.
    claimed_at: Vec<Option<f64>>,
    tracking: Vec<TrackingStats>,
    /// What the controller last said: tracking a reference, and the error to it (m).
    last: Vec<Reported>,
}

/// A robot's law and tracking error, as its controller last reported them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reported {
    pub tracking: bool,
    /// None when not tracking.
    pub tracking_error: Option<f64>,
}

/// Keeps `since` at the time `done` last became true (none while it is false).
fn latch(since: &mut Option<f64>, done: bool, t: f64) {
    match (done, *since) {
        (true, None) => *since = Some(t),
        (false, Some(_)) => *since = None,
        _ => {}
    }
}

impl TaskTracker {
    pub fn new(robots: usize) -> Self {
        Self {
            done_at: vec![None; robots],
            claimed_at: vec![None; robots],
            tracking: vec![TrackingStats::default(); robots],
            last: vec![Reported::default(); robots],
        }
    }

    /// Notes robot `i`'s command as of the state at simulated time `t`; `applied` is what the
    /// sim actually applies (after its guard).
    pub fn report_command(&mut self, i: usize, said: &Said, applied: &Applied, t: f64) {
        let s = &mut self.tracking[i];
        s.max_cmd_v = s.max_cmd_v.max(applied.v.abs());
        s.max_cmd_omega = s.max_cmd_omega.max(applied.omega.abs());
        if let Some(d) = said.reference_duration {
            s.reference_duration = d;
        }
        self.last[i] = Reported {
            tracking: said.tracking,
            tracking_error: said.tracking_error,
        };
        if let Some(e) = said.tracking_error {
            s.sum_sq += e * e;
            s.samples += 1;
            s.max = s.max.max(e);
        }
        latch(&mut self.claimed_at[i], said.claims_done, t);
    }

    pub fn reported(&self, i: usize) -> Reported {
        self.last[i]
    }

    pub fn tracking(&self, i: usize) -> &TrackingStats {
        &self.tracking[i]
    }

    /// Notes the referee's verdict on robot `i` in the state at simulated time `t`.
    pub fn judge(&mut self, i: usize, done: bool, t: f64) {
        latch(&mut self.done_at[i], done, t);
    }

    /// When the referee last judged robot `i` done (none: not done now).
    pub fn done_at(&self, i: usize) -> Option<f64> {
        self.done_at[i]
    }

    /// When the controller last said robot `i` was done (none: it does not say so now).
    pub fn claimed_at(&self, i: usize) -> Option<f64> {
        self.claimed_at[i]
    }

    pub fn done_count(&self) -> usize {
        self.done_at.iter().filter(|d| d.is_some()).count()
    }

    pub fn all_done(&self) -> bool {
        self.done_at.iter().all(Option::is_some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_protocol::wire::RobotCommand;

    #[test]
    fn done_time_is_when_the_robot_last_became_done() {
        let mut t = TaskTracker::new(2);
        t.judge(0, true, 1.0);
        t.judge(0, true, 2.0);
        assert_eq!(t.done_at(0), Some(1.0));
        assert!(!t.all_done());
        t.judge(0, false, 3.0);
        assert_eq!(t.done_at(0), None);
        t.judge(0, true, 4.0);
        t.judge(1, true, 4.5);
        assert_eq!(
            (t.done_at(0), t.done_count(), t.all_done()),
            (Some(4.0), 2, true)
        );
    }

    /// The controller's claim is kept beside the verdict and never decides it.
    #[test]
    fn a_claim_of_done_is_not_a_verdict() {
        let mut t = TaskTracker::new(1);
        let done = Said::decode(&RobotCommand::parking(0.0, 0.0, true));
        t.report_command(0, &done, &Applied::STOP, 1.0);
        assert_eq!(
            (t.claimed_at(0), t.done_at(0), t.all_done()),
            (Some(1.0), None, false)
        );
        let silent = Said::decode(&RobotCommand::parking(0.0, 0.0, false));
        t.report_command(0, &silent, &Applied::STOP, 2.0);
        t.judge(0, true, 2.0);
        assert_eq!(
            (t.claimed_at(0), t.done_at(0), t.all_done()),
            (None, Some(2.0), true)
        );
    }

    #[test]
    fn csv_rows_are_thinned_and_fixed_precision() {
        let dir = std::env::temp_dir().join(format!("fleet-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        let mut csv = TrajectoryCsv::create(&path, 2).unwrap().unwrap();
        let s = [RobotState {
            x: 1.0,
            y: -2.5,
            ..Default::default()
        }];
        for tick in 0..4 {
            let c = Applied {
                v: 0.25,
                omega: -0.125,
                ..Applied::STOP
            };
            csv.record(tick, tick as f64 * 0.02, &s, &[c]).unwrap();
        }
        csv.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines.len(), 3, "ticks 0 and 2 only: {text}");
        assert_eq!(
            lines[1],
            "0.000,0,1.000000,-2.500000,0.000000,0.000000,0.000000,0.250000,-0.125000,,,,"
        );
        assert!(TrajectoryCsv::create(&path, 0).unwrap().is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
