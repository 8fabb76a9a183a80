//! What a run writes: the shape of `summary.json`.
//!
//! One owner per field: the sim writes every field it measured; the manager adds what only it
//! knows (`controller_restarts`, `resources`, the swaps' programs: absent in a summary of the
//! sim alone) and changes nothing else (`fleet-manager/src/commands/run_summary.rs`).

use serde::{Deserialize, Serialize};

use crate::scenario::Obstacle;

/// JSON has no NaN or infinity: serde_json writes a non-finite float as `null`. Every plain
/// float of a summary reads `null` back as NaN (an optional one as absent), so that nothing
/// the sim measured, however wrong, makes its summary one its reader refuses.
mod nullable {
    use serde::{de::Error, Deserialize, Deserializer};

    pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    pub fn f64s<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
        let values: Vec<Option<f64>> = Vec::deserialize(d)?;
        let n = values.len();
        let values: Vec<f64> = values.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect();
        values
            .try_into()
            .map_err(|_| D::Error::invalid_length(n, &format!("{N} numbers").as_str()))
    }
}

/// Why a run ended: `summary.json`'s `ended_by`, one kebab-case word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndReason {
    /// Every task done (with `stop-when-done`).
    AllDone,
    /// The scenario's duration ran out.
    Duration,
    /// A signal (SIGINT, SIGTERM) ended it.
    Interrupted,
    /// A results file could not be written (a full disk).
    WriteFailed,
    /// A controller never connected or never answered tick 0: no tick ran.
    NoController,
    /// Under `fleet run`: a controller failed for good, and the manager stopped the sim.
    ControllerFailed,
    /// Under `fleet run`: the manager stopped a sim that hung.
    SimFailed,
}

impl EndReason {
    /// The word, as `summary.json` writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::AllDone => "all-done",
            Self::Duration => "duration",
            Self::Interrupted => "interrupted",
            Self::WriteFailed => "write-failed",
            Self::NoController => "no-controller",
            Self::ControllerFailed => "controller-failed",
            Self::SimFailed => "sim-failed",
        }
    }
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Percentiles of the state → commands round trip, in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    #[serde(deserialize_with = "nullable::f64")]
    pub p50: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub p99: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `samples` (sorted in place); zeros when empty.
    pub fn of(samples: &mut [f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| {
            samples[((q * samples.len() as f64).ceil() as usize).clamp(1, samples.len()) - 1]
        };
        Self {
            p50: at(0.50),
            p99: at(0.99),
            max: samples[samples.len() - 1],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotResult {
    pub id: usize,
    pub task: String,
    #[serde(deserialize_with = "nullable::f64s")]
    pub start: [f64; 3],
    #[serde(deserialize_with = "nullable::f64s")]
    pub goal: [f64; 3],
    #[serde(rename = "final")]
    #[serde(deserialize_with = "nullable::f64s")]
    pub final_pose: [f64; 3],
    #[serde(deserialize_with = "nullable::f64")]
    pub position_error_m: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub heading_error_rad: f64,
    pub done: bool,
    /// Simulated time at which the referee last judged the robot done (absent when not done).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub done_at_s: Option<f64>,
    /// When the controller last said the task was done (its `task_status`; absent when it never
    /// did or it is not done now). Its own view only: `done` and `done_at_s` are the referee's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claimed_done_at_s: Option<f64>,
    /// Tracking tasks only, measured by the referee against the task's own reference (the one
    /// the sim publishes), whatever the controller reports (m): for a trajectory, the distance
    /// from the robot to the reference at the same time; for a path, the distance to the path
    /// (cross-track); from tick 0 until the reference (trajectory) or the robot's progress
    /// (path) comes within `switch-distance` of the end, or the task is done. RMS and max over
    /// those ticks, and the error at the last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_rms_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_max_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_final_m: Option<f64>,
    /// Path tasks only: the referee's progress along the path at the end, and its length (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_progress_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_length_m: Option<f64>,
    /// Tracking tasks only: the controller's own claim of its tracking error (RMS and max of
    /// the `tracking_error` its commands carried, to its own reference point), beside the
    /// referee's; absent when it never reported one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claimed_tracking_rms_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub claimed_tracking_max_m: Option<f64>,
    /// Tracking tasks only: the reference's duration after time scaling (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_duration_s: Option<f64>,
    /// Tracking tasks only: the largest |V| and |ω| commanded over the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_cmd_v: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_cmd_omega: Option<f64>,
    /// Robot–robot contact starts this robot took part in (a pair that begins touching counts
    /// once, however long it stays; walls and obstacles not included).
    #[serde(default)]
    pub collisions: u64,
    /// The smallest distance from this robot's footprint to another robot's over the run,
    /// sampled each control tick (m; 0 from the first touch on; absent in a fleet of one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_clearance_m: Option<f64>,
    /// The controller group that drives it (`"fleet"` without `[[controllers]]`; absent in
    /// summaries of older runs).
    #[serde(default)]
    pub group: String,
}

/// One controller group's share of the run (`summary.json`'s `groups`, in the order of the
/// scenario's groups). The sim writes what it measured; the manager adds `program`,
/// `programs` and `restarts`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GroupResult {
    pub name: String,
    /// The robots it drives (ids, ascending).
    pub robots: Vec<usize>,
    /// `"local"` or `"remote"`.
    pub host: String,
    /// Every epoch that was in charge of it, in order (its first is its index + 1).
    pub epochs: Vec<u32>,
    /// Realtime: ticks at whose start its answer to the tick before was not there.
    pub deadline_misses: u64,
    /// Its robots' watchdog stops (each robot's stop counts once until its next command).
    pub watchdog_stops: u64,
    /// Its robots the referee judged done at the end.
    pub tasks_done: usize,
    /// The round trip and the controller's own time of its applied answers (µs).
    pub round_trip_us: Percentiles,
    pub controller_us: Percentiles,
    /// With tracking tasks among its robots: the referee's tracking error over all of them
    /// (RMS over every measured tick of every such robot, the largest max; m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_rms_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_max_m: Option<f64>,
    /// The manager's (absent in a summary of `fleet-sim` alone): the program in charge at
    /// the end (its last epoch's), the program of each of `epochs` (in their order), and how
    /// often it restarted the group's controller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub program: Option<crate::scenario::ControllerProgram>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub programs: Option<Vec<crate::scenario::ControllerProgram>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restarts: Option<u32>,
    /// The manager's, for a remote group (`host = "remote"`) only: its joins and its link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote: Option<RemoteResult>,
}

/// A remote group's joins over the run (the manager's: `summary.json`'s `groups[*].remote`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RemoteResult {
    /// Joins of the group that connected and were welcomed (each `fleet join` counts once,
    /// however many controllers it ran).
    pub joins: u32,
    /// Times the group's join was lost while the run went on (its process, or the link): each
    /// trips the group's watchdog, and the next join resumes it under a new epoch.
    pub links_lost: u32,
    /// The host name of each join, in order.
    pub hosts: Vec<String>,
}

/// Command samples the sim did not apply, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Ignored {
    /// Another schema version.
    pub schema: u64,
    /// A payload whose robot count is not the fleet's.
    pub robot_count: u64,
    /// An answer to a tick that is not the one due (stale or duplicate).
    pub tick: u64,
    /// From an epoch that is neither active nor a standby being brought in.
    pub epoch: u64,
    /// The same schema version but another layout fingerprint (built against other layouts).
    #[serde(default)]
    pub layout: u64,
    /// An answer to a tick the sim has not published yet.
    #[serde(default)]
    pub future_tick: u64,
}

/// The largest change of command at a swap, over all robots.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CommandJump {
    #[serde(deserialize_with = "nullable::f64")]
    pub v: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub omega: f64,
}

/// One live controller swap (scripted, `fleet swap`, or a restart after a failure).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SwapRecord {
    pub at_tick: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub at_s: f64,
    pub from_epoch: u32,
    pub to_epoch: u32,
    /// Ticks from the switch to the first applied command of the new epoch.
    pub missed_ticks: u64,
    /// The group whose controller was swapped (absent in summaries of older runs).
    #[serde(default)]
    pub group: String,
    pub max_command_jump: CommandJump,
    /// The programs of the two epochs (`"builtin"` or the command's words), filled in by the
    /// manager (the sim does not know them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_program: Option<crate::scenario::ControllerProgram>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_program: Option<crate::scenario::ControllerProgram>,
}

/// A realtime deadline miss (`summary.json`'s `first_deadline_miss` / `last_deadline_miss`,
/// and a `deadline-miss` line of `events.jsonl`): group `group`'s answer to state `tick` was
/// not there at the start of the next tick.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DeadlineMiss {
    /// The tick whose answer was missing, and its simulated time (s).
    pub tick: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub at_s: f64,
    pub group: String,
    /// The epoch in charge of the group then.
    pub epoch: u32,
    /// That epoch had just taken over (a swap or a restart) and not answered yet: the miss is
    /// one of the swap's `missed_ticks`, not the host's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub taking_over: bool,
    /// The epoch a swap or restart of the group was bringing in then (its standby starting
    /// beside the controller in charge), if one was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swapping_to: Option<u32>,
    /// From publishing state `tick` to the deadline (µs): no answer had come by then, so its
    /// round trip, if it came at all, was longer.
    #[serde(deserialize_with = "nullable::f64")]
    pub waited_us: f64,
}

/// A realtime sim overrun (`summary.json`'s `first_sim_overrun` / `last_sim_overrun`, and a
/// `sim-overrun` line of `events.jsonl`): the physics of `tick` ended after the next tick's
/// start.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimOverrun {
    /// The tick, and its simulated time (s).
    pub tick: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub at_s: f64,
    /// The sim's own time on the tick (µs; as `sim_us` measures it).
    #[serde(deserialize_with = "nullable::f64")]
    pub tick_us: f64,
    /// How long after the next tick's start its physics ended (µs).
    #[serde(deserialize_with = "nullable::f64")]
    pub late_us: f64,
}

/// CPU and memory of the run's processes, sampled by the manager from /proc.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Resources {
    /// CPU time over wall time of the sim and of the controllers (all epochs together), %.
    #[serde(deserialize_with = "nullable::f64")]
    pub cpu_percent_sim: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub cpu_percent_controller: f64,
    /// Peak resident memory of the sim, of the controller (the largest epoch), of the manager.
    #[serde(deserialize_with = "nullable::f64")]
    pub peak_rss_mb_sim: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub peak_rss_mb_controller: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub peak_rss_mb_manager: f64,
    /// Peak size of the run's shared-memory files in /dev/shm (pages touched).
    #[serde(deserialize_with = "nullable::f64")]
    pub shm_mb: f64,
}

impl Resources {
    /// RSS of every process plus the shared memory (MB).
    pub fn total_mb(&self) -> f64 {
        self.peak_rss_mb_sim + self.peak_rss_mb_controller + self.peak_rss_mb_manager + self.shm_mb
    }
}

/// What the sim recorded for Foxglove (`--mcap`) or served live (`--live`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Recording {
    /// The MCAP file, if one was written.
    pub mcap: Option<String>,
    /// The live view's address, if it was served.
    pub live: Option<String>,
    /// Every K-th control tick was due for recording.
    pub every: u64,
    /// Ticks written: to the file, or (live only) to the subscribed clients. Due are every
    /// K-th tick and the last; without a file, only those while a client was subscribed.
    pub ticks_recorded: u64,
    /// Ticks due but not recorded: the recorder was behind the sim (the sim never waits).
    pub ticks_dropped: u64,
    /// Why the recording failed, if it did (the run's results stand).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The arena of the run, for whoever draws it (`fleet plot`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldLayout {
    /// Arena width and height (m), centred on the origin.
    #[serde(deserialize_with = "nullable::f64s")]
    pub size: [f64; 2],
    pub obstacles: Vec<Obstacle>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub robots: usize,
    pub mode: String,
    /// Lockstep with `timing.pipeline`: physics k → k+1 ran with the commands of tick k−1
    /// while the controller computed tick k.
    #[serde(default)]
    pub pipeline: bool,
    pub physics_hz: u32,
    pub control_hz: u32,
    pub ticks: u64,
    #[serde(deserialize_with = "nullable::f64")]
    pub sim_time_s: f64,
    /// Wall-clock time of the simulation loop (not process start-up).
    #[serde(deserialize_with = "nullable::f64")]
    pub wall_time_s: f64,
    #[serde(deserialize_with = "nullable::f64")]
    pub realtime_factor: f64,
    pub deadline_misses: u64,
    /// Realtime ticks whose own physics did not finish within the tick.
    pub sim_overruns: u64,
    /// Realtime: the first and the last deadline miss and sim overrun, located (absent when
    /// there was none; `events.jsonl` lists the first 100 of each kind).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_deadline_miss: Option<DeadlineMiss>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_deadline_miss: Option<DeadlineMiss>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_sim_overrun: Option<SimOverrun>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_sim_overrun: Option<SimOverrun>,
    pub watchdog_stops: u64,
    /// Commands with NaN or ±inf: never applied, the robot is stopped instead.
    pub commands_rejected: u64,
    /// Commands beyond v-max / omega-max: clamped.
    pub commands_clamped: u64,
    /// The run's `[noise]` table, when some key of it is on (absent without noise, as with a
    /// table of zeros: such a summary is the one without the table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<crate::scenario::section::NoiseSection>,
    /// With `[noise]` on: the robots' commands its link dropped (one per robot and sample).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commands_dropped: Option<u64>,
    pub samples_ignored: Ignored,
    pub swaps: Vec<SwapRecord>,
    /// The manager's (absent in a summary of `fleet-sim` alone): how often it restarted the
    /// controller.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_restarts: Option<u32>,
    /// The manager's, when the run has a remote group: joins refused (a wrong or no secret,
    /// an unknown group, a group already joined, another build). A refused join gets no
    /// epoch, and Zenoh refuses a wrong secret before the join could name its group: the run
    /// counts them, not a group.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joins_refused: Option<u32>,
    pub round_trip_us: Percentiles,
    /// Realtime: how late each tick started against its wall-clock slot (µs).
    pub tick_jitter_us: Percentiles,
    /// The sim's own time per control tick (µs): its physics steps, and the rest of its work
    /// on the tick (the states read out with the clearance sample, judged and published, the
    /// CSV row): everything but waiting for commands.
    #[serde(default)]
    pub sim_us: Percentiles,
    /// The controller's own time per control tick, as it reports it in each command sample's
    /// `compute_ns` (µs; zeros when it reports none).
    #[serde(default)]
    pub controller_us: Percentiles,
    /// Robot–robot contact starts over the run, from rapier's contact events (a pair that
    /// begins touching counts once, however long it stays).
    #[serde(default)]
    pub collisions: u64,
    /// With tracking tasks in the run: the referee's tracking error over every such robot
    /// (RMS over all their measured ticks, the largest max; m). Per robot and per group in
    /// `per_robot` and `groups`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_rms_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_max_m: Option<f64>,
    /// Filled in by the manager: what the run's processes used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resources: Option<Resources>,
    pub all_done: bool,
    /// Why the run ended.
    pub ended_by: EndReason,
    /// The MCAP recording and live view, when asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<Recording>,
    /// The arena and its obstacles (absent in summaries of older runs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<WorldLayout>,
    /// The controller groups, in the scenario's order (one, `"fleet"`, without
    /// `[[controllers]]`; absent in summaries of older runs).
    #[serde(default)]
    pub groups: Vec<GroupResult>,
    pub per_robot: Vec<RobotResult>,
}

impl Summary {
    /// `summary.json`'s text, as the sim and the manager write it (pretty, one final newline;
    /// a non-finite float is `null`).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary is JSON") + "\n"
    }

    /// A summary from the text [`Summary::to_json`] writes (`null` floats read as NaN).
    pub fn from_json(text: &str) -> serde_json::Result<Self> {
        serde_json::from_str(text)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_end_reason_is_one_word_written_and_read_back_and_nothing_else_is_one() {
        use EndReason::*;
        let all = [
            AllDone,
            Duration,
            Interrupted,
            WriteFailed,
            NoController,
            ControllerFailed,
            SimFailed,
        ];
        for reason in all {
            let json = serde_json::to_string(&reason).unwrap();
            assert_eq!(json, format!("\"{}\"", reason.as_str()));
            assert_eq!(serde_json::from_str::<EndReason>(&json).unwrap(), reason);
        }
        assert!(serde_json::from_str::<EndReason>("\"finished\"").is_err());
    }

    #[test]
    fn non_finite_floats_come_back_as_nan_not_an_error() {
        let mut robot: RobotResult = serde_json::from_str(
            r#"{"id":0,"task":"park","start":[0,0,0],"goal":[1,0,0],"final":[1,0,0],
            "position_error_m":0,"heading_error_rad":0,"done":false}"#,
        )
        .unwrap();
        robot.final_pose = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        robot.position_error_m = f64::INFINITY;
        robot.tracking_rms_m = Some(f64::NAN);
        let text = serde_json::to_string(&robot).unwrap();
        assert!(text.contains(r#""final":[null,null,null]"#), "{text}");
        let back: RobotResult = serde_json::from_str(&text).unwrap();
        assert!(back.final_pose.iter().all(|v| v.is_nan()));
        assert!(back.position_error_m.is_nan());
        assert_eq!(back.tracking_rms_m, None);
        assert_eq!(back.start, [0.0; 3]);
        let e = serde_json::from_str::<RobotResult>(&text.replace("[null,null,null]", "[1]"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("3 numbers"), "{e}");
    }

    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        let p = Percentiles::of(&mut v);
        assert_eq!((p.p50, p.p99, p.max), (50.0, 99.0, 100.0));
        assert_eq!(Percentiles::of(&mut []), Percentiles::default());
        let mut one = [7.0];
        assert_eq!(Percentiles::of(&mut one).p50, 7.0);
    }
}
