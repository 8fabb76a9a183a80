//! `[timing]`: the rates, the mode and the watchdogs. Its resolved form ([`super::super::Timing`])
//! is this struct, with `--mode` laid over `mode`.

use serde::{Deserialize, Serialize};

use super::{Keys, Section};
use crate::ranges::{Zero, MAX_CONTROL_HZ, MAX_PHYSICS_HZ, MAX_TIMEOUT_S};
use crate::scenario::{Mode, ScenarioError};

/// rapier's worker threads, at most.
const MAX_PHYSICS_THREADS: u32 = 64;

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct TimingSection {
    /// Physics steps per simulated second, 1 to 10,000.
    pub physics_hz: u32,
    /// Control ticks per simulated second, 1 to 1,000; divides `physics-hz`.
    pub control_hz: u32,
    pub mode: Mode,
    /// Realtime watchdog (s of wall-clock time without a fresh command), in (0, a day].
    pub command_timeout: f64,
    /// Lockstep watchdog (s of wall-clock time the sim waits for one tick's commands).
    pub lockstep_timeout: f64,
    /// Lockstep only: step physics for tick k+1 while the controller computes tick k (the
    /// commands of tick k−1 drive it: realtime's one-tick actuation delay, deterministic).
    pub pipeline: bool,
    /// rapier's worker threads, 0 to 64; 0: chosen by the mode (see configs/README.md).
    pub physics_threads: u32,
}

impl Default for TimingSection {
    fn default() -> Self {
        Self {
            physics_hz: 200,
            control_hz: 50,
            mode: Mode::Lockstep,
            command_timeout: 0.1,
            lockstep_timeout: 5.0,
            pipeline: false,
            physics_threads: 0,
        }
    }
}

impl Section for TimingSection {
    const TABLE: &'static str = "timing";

    /// Checked with the mode in force (`--mode` laid over the file's).
    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError> {
        k.count(
            "physics-hz",
            self.physics_hz.into(),
            1,
            MAX_PHYSICS_HZ.into(),
        )?;
        k.count(
            "control-hz",
            self.control_hz.into(),
            1,
            MAX_CONTROL_HZ.into(),
        )?;
        if !self.physics_hz.is_multiple_of(self.control_hz) {
            return Err(k.fail(
                "control-hz",
                format!(
                    "{} does not divide physics-hz = {}",
                    self.control_hz, self.physics_hz
                ),
            ));
        }
        k.seconds(
            "command-timeout",
            self.command_timeout,
            Zero::Refused,
            MAX_TIMEOUT_S,
        )?;
        k.seconds(
            "lockstep-timeout",
            self.lockstep_timeout,
            Zero::Refused,
            MAX_TIMEOUT_S,
        )?;
        if self.pipeline && self.mode == Mode::Realtime {
            return Err(k.fail(
                "pipeline",
                "realtime already pipelines (the sim steps physics while the controller \
                 computes): pipeline = true is for lockstep; drop it or use --set \
                 timing.pipeline=false",
            ));
        }
        k.count(
            "physics-threads",
            self.physics_threads.into(),
            0,
            MAX_PHYSICS_THREADS.into(),
        )
    }
}

impl TimingSection {
    /// `fleet check`'s line: `lockstep mode, physics 200 Hz, control 50 Hz (4 steps per tick),
    /// 1500 ticks` for a run of `total_ticks`.
    pub fn summary(&self, total_ticks: u64) -> String {
        format!(
            "{} mode{}, physics {} Hz, control {} Hz ({} steps per tick), {total_ticks} ticks",
            self.mode.as_str(),
            if self.pipeline { " (pipelined)" } else { "" },
            self.physics_hz,
            self.control_hz,
            self.steps_per_tick(),
        )
    }

    /// `fleet check`'s watchdogs line.
    pub fn watchdogs(&self) -> String {
        format!(
            "command-timeout {} s (realtime), lockstep-timeout {} s",
            self.command_timeout, self.lockstep_timeout
        )
    }

    /// Physics steps per control tick.
    pub fn steps_per_tick(&self) -> u32 {
        self.physics_hz / self.control_hz
    }

    pub fn physics_dt(&self) -> f64 {
        1.0 / self.physics_hz as f64
    }

    pub fn control_dt(&self) -> f64 {
        1.0 / self.control_hz as f64
    }
}
