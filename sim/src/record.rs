//! What the sim records while it runs: `trajectories.csv`, and each robot's task status.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use fleet_protocol::wire::{RobotCommand, RobotState, TaskPhase, TaskStatus};

pub const CSV_HEADER: &str = "t,robot,x,y,theta,v,omega,cmd_v,cmd_omega,ref_x,ref_y";

/// The command the sim applies to a robot, with the reference the controller reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    pub v: f64,
    pub omega: f64,
    /// NaN when the robot has no reference (parking).
    pub ref_x: f64,
    pub ref_y: f64,
}

impl Applied {
    pub const STOP: Applied = Applied {
        v: 0.0,
        omega: 0.0,
        ref_x: f64::NAN,
        ref_y: f64::NAN,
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
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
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
            if c.ref_x.is_finite() && c.ref_y.is_finite() {
                writeln!(self.out, "{:.6},{:.6}", c.ref_x, c.ref_y)?;
            } else {
                writeln!(self.out, ",")?;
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

/// Tracking statistics of one robot, from what its controller reported.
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

/// Each robot's task status as its controller last reported it, when it became done, and its
/// tracking statistics.
pub struct TaskTracker {
    done_at: Vec<Option<f64>>,
    tracking: Vec<TrackingStats>,
    /// What the controller last said: tracking a reference, and the error to it (m).
    last: Vec<Reported>,
}

/// A robot's law and tracking error, as its controller last reported them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reported {
    pub tracking: bool,
    /// NaN when not tracking.
    pub tracking_error: f64,
}

impl TaskTracker {
    pub fn new(robots: usize) -> Self {
        Self {
            done_at: vec![None; robots],
            tracking: vec![TrackingStats::default(); robots],
            last: vec![
                Reported {
                    tracking: false,
                    tracking_error: f64::NAN,
                };
                robots
            ],
        }
    }

    /// Notes robot `i`'s command as of the state at simulated time `t`; `applied` is what the
    /// sim actually applies (after its guard).
    pub fn report_command(&mut self, i: usize, cmd: &RobotCommand, applied: &Applied, t: f64) {
        let s = &mut self.tracking[i];
        s.max_cmd_v = s.max_cmd_v.max(applied.v.abs());
        s.max_cmd_omega = s.max_cmd_omega.max(applied.omega.abs());
        if cmd.reference_duration.is_finite() && cmd.reference_duration > 0.0 {
            s.reference_duration = cmd.reference_duration;
        }
        let tracking = cmd.phase == TaskPhase::Tracking as u32;
        self.last[i] = Reported {
            tracking,
            tracking_error: if tracking {
                cmd.tracking_error
            } else {
                f64::NAN
            },
        };
        if tracking && cmd.tracking_error.is_finite() {
            s.sum_sq += cmd.tracking_error * cmd.tracking_error;
            s.samples += 1;
            s.max = s.max.max(cmd.tracking_error);
        }
        self.report(i, cmd.task_status, t);
    }

    pub fn reported(&self, i: usize) -> Reported {
        self.last[i]
    }

    pub fn tracking(&self, i: usize) -> &TrackingStats {
        &self.tracking[i]
    }

    /// Notes robot `i`'s status word as of the state at simulated time `t`.
    pub fn report(&mut self, i: usize, status: u32, t: f64) {
        let done = status == TaskStatus::Done as u32;
        match (done, self.done_at[i]) {
            (true, None) => self.done_at[i] = Some(t),
            (false, Some(_)) => self.done_at[i] = None,
            _ => {}
        }
    }

    pub fn done_at(&self, i: usize) -> Option<f64> {
        self.done_at[i]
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

    #[test]
    fn done_time_is_when_the_robot_last_became_done() {
        let mut t = TaskTracker::new(2);
        t.report(0, TaskStatus::Done as u32, 1.0);
        t.report(0, TaskStatus::Done as u32, 2.0);
        assert_eq!(t.done_at(0), Some(1.0));
        assert!(!t.all_done());
        t.report(0, TaskStatus::Active as u32, 3.0);
        assert_eq!(t.done_at(0), None);
        t.report(0, TaskStatus::Done as u32, 4.0);
        t.report(1, TaskStatus::Done as u32, 4.5);
        assert_eq!(
            (t.done_at(0), t.done_count(), t.all_done()),
            (Some(4.0), 2, true)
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
            "0.000,0,1.000000,-2.500000,0.000000,0.000000,0.000000,0.250000,-0.125000,,"
        );
        assert!(TrajectoryCsv::create(&path, 0).unwrap().is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
