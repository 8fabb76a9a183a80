//! Wire types: every payload and user header that crosses shared memory.
//!
//! All are `#[repr(C)]`, fixed-size, `Copy`, and carry an explicit iceoryx2 `type_name` so
//! that the sim, the controller and the manager agree on the service type whichever crate
//! they are built in. Changing any layout means bumping [`SCHEMA_VERSION`].

use iceoryx2::prelude::ZeroCopySend;

use crate::scenario::Pose;

/// Version of every layout in this file, and of what its fields mean. A process refuses
/// samples of another version. 2: a swap request carries the new `[controller]` table's TOML
/// text (`controller`), not the path of a file for the manager to read. 3: the state and
/// command headers carry the [`LAYOUT_FINGERPRINT`](crate::layout::LAYOUT_FINGERPRINT); a
/// state carries the referee's verdict (`task_done`); the fleet description service; the
/// handover carries opaque bytes; a swap request may name a program; the run status names a
/// refused epoch and why. 4: a command header carries the controller's own time
/// (`compute_ns`). 5: controller groups: each group of robots has its own command and handover
/// services and its own active epoch ([`StateHeader::active_epochs`]); control requests name a
/// group and may detach one. 6: a state carries the task's reference at its tick, computed by
/// the sim (`ref_*`, and a path's progress and closest point: `path_*`).
pub const SCHEMA_VERSION: u32 = 6;

/// Most controller groups a run may have: the state header and the run status carry one word
/// per group in fixed arrays of this length.
pub const MAX_GROUPS: usize = 16;

pub use crate::layout::LAYOUT_FINGERPRINT;

/// What another build put in a header (or the fleet description): a schema version or a
/// layout fingerprint that is not this build's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WireMismatch {
    #[error(
        "the sim speaks wire schema version {0}, this program {SCHEMA_VERSION}: build both from \
         the same release"
    )]
    Schema(u32),
    #[error(
        "the sim's wire layout fingerprint is {0:#018x}, this program's \
         {LAYOUT_FINGERPRINT:#018x}: it was built against other layouts of the wire types"
    )]
    Layout(u64),
}

/// Checks a header's schema version and layout fingerprint against this build's.
pub fn check_wire(schema_version: u32, layout_fingerprint: u64) -> Result<(), WireMismatch> {
    if schema_version != SCHEMA_VERSION {
        return Err(WireMismatch::Schema(schema_version));
    }
    if layout_fingerprint != LAYOUT_FINGERPRINT {
        return Err(WireMismatch::Layout(layout_fingerprint));
    }
    Ok(())
}

/// `ALL` (every value, in word order) and `from_wire` (a word back to its value; unknown words
/// are `None`) for a `#[repr(u32)]` enum of the wire, so that a word is decoded once and then
/// matched, never compared with `x == E::V as u32`.
macro_rules! wire_words {
    ($($enum:ident: $($value:ident),+;)+) => {$(
        impl $enum {
            pub const ALL: &'static [Self] = &[$(Self::$value),+];

            /// Decodes a word from the wire; unknown words are `None`.
            pub fn from_wire(word: u32) -> Option<Self> {
                Self::ALL.iter().copied().find(|v| *v as u32 == word)
            }
        }

        // A variant missing from the list is a compile error here.
        const _: fn($enum) = |v| match v {
            $($enum::$value)|+ => {}
        };
    )+};
}

wire_words! {
    RobotStatus: Ok, Colliding, Stalled, WatchdogStopped;
    TaskStatus: Active, Done;
    TaskPhase: Parking, Tracking;
    RunPhase: WaitingForController, Running, Finished, Ending;
    WaitReason: Nothing, ControllerConnect, FirstCommands, Commands, Standby, SwapRequest;
    Refusal: None, Schema, Layout, RobotCount, FutureTick, StaleTick;
    ControlKind: Activate, Detach;
}

/// What the sim reports about one robot.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RobotStatus {
    /// Driving normally.
    #[default]
    Ok = 0,
    /// Touching a wall, an obstacle or another robot.
    Colliding = 1,
    /// Commanded to move but not moving: wheels at their torque limit or slipping.
    Stalled = 2,
    /// No fresh command arrived in time: the sim stopped the wheels.
    WatchdogStopped = 3,
}

impl RobotStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Colliding => "colliding",
            Self::Stalled => "stalled",
            Self::WatchdogStopped => "watchdog-stopped",
        }
    }
}

/// One robot's state at a control tick, as measured in the physics world.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::RobotState")]
pub struct RobotState {
    /// Position (m) and heading (rad, counter-clockwise from world x) of the chassis centre.
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Measured forward speed (m/s) and yaw rate (rad/s) of the body.
    pub v: f64,
    pub omega: f64,
    /// Spin of the left and right wheel (rad/s).
    pub wheel_left: f64,
    pub wheel_right: f64,
    /// A [`RobotStatus`] word.
    pub status: u32,
    /// The referee's verdict (1: this robot's task is done, 0: not yet), judged by the sim
    /// from the measured state and the tolerances of the scenario as resolved at start, the
    /// same for every controller ([`crate::referee`]).
    pub task_done: u32,
    /// The task's reference at this tick's time (t = tick / control-hz from tick 0), computed
    /// by the sim from the scenario as resolved at start ([`crate::reference::build`], then
    /// [`Reference::sample`](crate::reference::Reference::sample)); NaN for a park task. Past
    /// the reference's end: its last pose at rest (speeds and acceleration 0).
    pub ref_x: f64,
    pub ref_y: f64,
    pub ref_theta: f64,
    /// Reference speed (m/s, ≥ 0: a reference drives forward), yaw rate (rad/s) and rate of
    /// change of speed along the heading (m/s²): with them ẋ = V cos θ, ẏ = V sin θ,
    /// ẍ = a cos θ − V ω sin θ, ÿ = a sin θ + V ω cos θ.
    pub ref_v: f64,
    pub ref_omega: f64,
    pub ref_accel: f64,
    /// Path tasks only (NaN otherwise): the referee's progress along the path (the arc length
    /// of the path's point nearest to the robot, searched ahead of the last progress only, so
    /// it never decreases; m) and that point.
    pub path_progress: f64,
    pub path_x: f64,
    pub path_y: f64,
}

impl RobotState {
    /// The measured pose.
    pub fn pose(&self) -> Pose {
        Pose::new(self.x, self.y, self.theta)
    }

    /// The task's reference at this tick as the sim published it (None for a park task).
    pub fn reference(&self) -> Option<PublishedReference> {
        self.ref_x.is_finite().then_some(PublishedReference {
            x: self.ref_x,
            y: self.ref_y,
            theta: self.ref_theta,
            v: self.ref_v,
            omega: self.ref_omega,
            accel: self.ref_accel,
        })
    }

    /// A path task's progress (m) and the path's point nearest to the robot, as the referee
    /// measured them (None for other tasks).
    pub fn path_point(&self) -> Option<(f64, [f64; 2])> {
        self.path_progress
            .is_finite()
            .then_some((self.path_progress, [self.path_x, self.path_y]))
    }

    /// Sets the reference fields to "none" (NaN): a park task.
    pub fn clear_reference(&mut self) {
        self.ref_x = f64::NAN;
        self.ref_y = f64::NAN;
        self.ref_theta = f64::NAN;
        self.ref_v = f64::NAN;
        self.ref_omega = f64::NAN;
        self.ref_accel = f64::NAN;
        self.clear_path_point();
    }

    /// Sets the path fields to "none" (NaN): not a path task.
    pub fn clear_path_point(&mut self) {
        self.path_progress = f64::NAN;
        self.path_x = f64::NAN;
        self.path_y = f64::NAN;
    }
}

impl Default for RobotState {
    /// At the origin, at rest, status ok, not done, no reference (NaN).
    fn default() -> Self {
        let mut s = Self {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 0.0,
            omega: 0.0,
            wheel_left: 0.0,
            wheel_right: 0.0,
            status: 0,
            task_done: 0,
            ref_x: 0.0,
            ref_y: 0.0,
            ref_theta: 0.0,
            ref_v: 0.0,
            ref_omega: 0.0,
            ref_accel: 0.0,
            path_progress: 0.0,
            path_x: 0.0,
            path_y: 0.0,
        };
        s.clear_reference();
        s
    }
}

/// The reference of one robot at one tick, as a state sample carries it
/// ([`RobotState::reference`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedReference {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub v: f64,
    pub omega: f64,
    /// dV/dt along the heading (m/s²).
    pub accel: f64,
}

impl PublishedReference {
    /// The flat outputs' velocity (ẋ, ẏ) and acceleration (ẍ, ÿ).
    pub fn flat_derivatives(&self) -> ([f64; 2], [f64; 2]) {
        let (s, c) = self.theta.sin_cos();
        let vw = self.v * self.omega;
        (
            [self.v * c, self.v * s],
            [self.accel * c - vw * s, self.accel * s + vw * c],
        )
    }
}

/// What a controller says about one robot's task: its own view, for the results and the
/// recordings. The sim does not judge by it (the referee does: [`RobotState::task_done`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TaskStatus {
    /// Still working on the task.
    #[default]
    Active = 0,
    /// Task complete (parked within tolerance).
    Done = 1,
}

impl TaskStatus {
    pub fn of(done: bool) -> Self {
        if done {
            Self::Done
        } else {
            Self::Active
        }
    }
}

/// Which law drives a robot at this tick.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TaskPhase {
    /// The parking law (a park task, or the end of a tracking task).
    #[default]
    Parking = 0,
    /// A tracker following the task's reference.
    Tracking = 1,
}

/// One robot's command for a control tick, in the `cmd_vel` convention, with what the
/// controller knows about the task (for the results; the sim does not steer by it).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("fleet::RobotCommand")]
pub struct RobotCommand {
    /// Forward speed (m/s) and yaw rate (rad/s).
    pub v: f64,
    pub omega: f64,
    /// The reference point being tracked (NaN while parking).
    pub ref_x: f64,
    pub ref_y: f64,
    /// Distance from the robot to that reference point (m; NaN while parking).
    pub tracking_error: f64,
    /// Duration of the task's reference after time scaling (s; 0 for a park task).
    pub reference_duration: f64,
    /// A [`TaskStatus`] word.
    pub task_status: u32,
    /// A [`TaskPhase`] word.
    pub phase: u32,
}

impl RobotCommand {
    /// A command with no reference (parking, or stopped).
    pub fn parking(v: f64, omega: f64, done: bool) -> Self {
        Self {
            v,
            omega,
            ref_x: f64::NAN,
            ref_y: f64::NAN,
            tracking_error: f64::NAN,
            reference_duration: 0.0,
            task_status: TaskStatus::of(done) as u32,
            phase: TaskPhase::Parking as u32,
        }
    }
}

/// Header flag: this is the last state sample of the run; controllers exit after it.
pub const STATE_FLAG_END_OF_RUN: u32 = 1;

/// User header of a state sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("fleet::StateHeader")]
pub struct StateHeader {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// Bit set of `STATE_FLAG_*`.
    pub flags: u32,
    /// The sender's [`LAYOUT_FINGERPRINT`]: a reader built against other layouts refuses it.
    pub layout_fingerprint: u64,
    /// Control tick this state belongs to (0, 1, 2, …).
    pub tick: u64,
    /// Simulated time at this tick (s).
    pub sim_time: f64,
    /// Number of robots in the payload slice (the whole fleet, every group).
    pub robot_count: u32,
    /// Controller groups in the run (1 without `[[controllers]]`; at most [`MAX_GROUPS`]).
    pub group_count: u32,
    /// Per group (by its index in the fleet description's `groups`): the controller epoch
    /// whose commands the sim applies to that group's robots. A controller of group g is in
    /// charge when `active_epochs[g]` is its epoch. Words past `group_count` are 0.
    pub active_epochs: [u32; MAX_GROUPS],
}

/// User header of a command sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("fleet::CommandHeader")]
pub struct CommandHeader {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// Epoch of the controller that computed these commands.
    pub epoch: u32,
    /// The sender's [`LAYOUT_FINGERPRINT`]: the sim refuses samples built against other
    /// layouts, and says so ([`Refusal::Layout`]).
    pub layout_fingerprint: u64,
    /// The state tick these commands answer.
    pub tick: u64,
    /// Number of commands in the payload slice: one per robot of the sender's group, in the
    /// order of that group's `robots` in the fleet description.
    pub robot_count: u32,
    /// The controller's own time on this tick (ns): from taking the state sample to
    /// sending this one, saturating at `u32::MAX`; 0 when it does not say.
    pub compute_ns: u32,
    /// `CLOCK_MONOTONIC` (ns) when the controller sent the sample.
    pub sent_at_ns: u64,
}

impl StateHeader {
    /// A header of this build's schema and layout; `active_epochs` holds one epoch per group
    /// (at most [`MAX_GROUPS`]: the rest are ignored).
    pub fn new(
        flags: u32,
        tick: u64,
        sim_time: f64,
        robot_count: u32,
        active_epochs: &[u32],
    ) -> Self {
        let group_count = active_epochs.len().min(MAX_GROUPS);
        let mut epochs = [0; MAX_GROUPS];
        epochs[..group_count].copy_from_slice(&active_epochs[..group_count]);
        Self {
            schema_version: SCHEMA_VERSION,
            flags,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            tick,
            sim_time,
            robot_count,
            group_count: group_count as u32,
            active_epochs: epochs,
        }
    }

    /// The epoch in charge of group `group` (0 for a group the header does not have).
    pub fn active_epoch(&self, group: usize) -> u32 {
        if group < self.group_count as usize && group < MAX_GROUPS {
            self.active_epochs[group]
        } else {
            0
        }
    }
}

impl CommandHeader {
    /// A header of this build's schema and layout.
    pub fn new(epoch: u32, tick: u64, robot_count: u32, sent_at_ns: u64) -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            epoch,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            tick,
            robot_count,
            compute_ns: 0,
            sent_at_ns,
        }
    }
}

/// User header of the fleet description sample: the resolved scenario as UTF-8 JSON text in
/// the `[u8]` payload ([`crate::description`]), published once by the sim before tick 0.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("fleet::DescriptionHeader")]
pub struct DescriptionHeader {
    pub schema_version: u32,
    /// Robots in the fleet (the length of every state sample).
    pub robot_count: u32,
    pub layout_fingerprint: u64,
    /// Bytes of JSON text in the payload.
    pub text_len: u64,
}

/// Phase of a run, as reported on the status service.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RunPhase {
    /// Waiting for a controller to connect.
    #[default]
    WaitingForController = 0,
    Running = 1,
    /// The sim has written its results and is about to exit.
    Finished = 2,
    /// The last state sample (end-of-run flag) is out: the controllers exit, the sim writes its
    /// results. Published before that sample, so a controller's exit 0 after it is expected.
    Ending = 3,
}

/// What the sim is waiting for, published in [`RunStatus::waiting_for`] a few times a second
/// during every wait (so that silence on the status service means a stopped or stuck sim, and
/// a long wait can be told from a stuck one by its reason and its bound).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaitReason {
    /// Not waiting: stepping physics, or paced by the wall clock (realtime).
    #[default]
    Nothing = 0,
    /// Tick 0: for a controller to connect (bounded by the startup timeout).
    ControllerConnect = 1,
    /// Tick 0: for the first commands (bounded by the startup timeout).
    FirstCommands = 2,
    /// Lockstep: for a tick's commands (bounded by `lockstep-timeout`).
    Commands = 3,
    /// A swap's tick: for the standby controller to be ready (bounded by the startup timeout).
    Standby = 4,
    /// A scripted swap's tick: for the manager's activation request (the startup timeout).
    SwapRequest = 5,
}

impl WaitReason {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Nothing => "nothing",
            Self::ControllerConnect => "a controller to connect",
            Self::FirstCommands => "the first commands",
            Self::Commands => "the tick's commands",
            Self::Standby => "the standby controller",
            Self::SwapRequest => "the manager's swap request",
        }
    }
}

/// Progress of a run, published by the sim a few times a second for the manager.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("fleet::RunStatus")]
pub struct RunStatus {
    pub schema_version: u32,
    /// A [`RunPhase`] word.
    pub phase: u32,
    pub tick: u64,
    pub sim_time: f64,
    pub duration: f64,
    pub robots_total: u32,
    pub robots_done: u32,
    pub deadline_misses: u64,
    pub watchdog_stops: u64,
    /// Simulated seconds per wall-clock second so far.
    pub realtime_factor: f64,
    /// The epoch whose commands the sim applies now to group 0 (every group's: `active_epochs`).
    pub active_epoch: u32,
    /// The highest epoch from which the sim has received a well-formed command sample, over
    /// every group (per group: `newest_epochs_seen`).
    pub newest_epoch_seen: u32,
    /// 1 while the watchdog holds robots of any group stopped for want of commands (which
    /// groups: `watchdog_groups`).
    pub watchdog_active: u32,
    /// A [`WaitReason`] word: what the sim waits for as it publishes this (0: nothing). It was
    /// a reserved zero word before.
    pub waiting_for: u32,
    /// The epoch whose command samples the sim last refused (0: none), and a [`Refusal`] word
    /// saying why: so that a controller that speaks another schema or layout, or answers
    /// ticks that were never published, is reported by name instead of as a controller that
    /// never became ready.
    pub refused_epoch: u32,
    pub refusal: u32,
    /// Controller groups in the run; the arrays below hold one entry per group (by index).
    pub group_count: u32,
    /// Bit g set: the watchdog holds group g's robots stopped.
    pub watchdog_groups: u32,
    /// Bit g set: the wait in `waiting_for` is for group g (its commands, its standby).
    pub waiting_groups: u32,
    /// Bit g set: group g is detached ([`ControlKind::Detach`]): lockstep does not wait for it
    /// and its robots are held stopped until an epoch of it is activated.
    pub detached_groups: u32,
    /// Per group: the epoch whose commands the sim applies now.
    pub active_epochs: [u32; MAX_GROUPS],
    /// Per group: the highest epoch of that group from which the sim has received a
    /// well-formed command sample (a standby is ready once this reaches its epoch).
    pub newest_epochs_seen: [u32; MAX_GROUPS],
    /// Per group: realtime deadline misses so far (their sum is `deadline_misses`).
    pub group_deadline_misses: [u64; MAX_GROUPS],
}

/// Why the sim refused a command sample ([`RunStatus::refusal`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Refusal {
    #[default]
    None = 0,
    /// Another [`SCHEMA_VERSION`].
    Schema = 1,
    /// The same schema version but another [`LAYOUT_FINGERPRINT`]: built against other
    /// layouts of the wire types.
    Layout = 2,
    /// Not one command per robot of the sender's group.
    RobotCount = 3,
    /// An answer to a tick the sim has not published.
    FutureTick = 4,
    /// The epoch in charge, from its own publisher, answering a tick it answered already (or
    /// an older one) while a newer state is out.
    StaleTick = 5,
}

impl Refusal {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::None => "nothing refused",
            Self::Schema => "its samples carry another wire schema version",
            Self::Layout => {
                "its samples carry another layout fingerprint (built against other wire layouts)"
            }
            Self::RobotCount => "its samples do not hold one command per robot of its group",
            Self::FutureTick => "it answers ticks the sim has not published",
            Self::StaleTick => {
                "it answers stale ticks (ticks it answered already, while a newer state was out)"
            }
        }
    }
}

/// What the manager asks of the sim.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlKind {
    /// Apply `epoch`'s commands to group `group` from the first tick ≥ `not_before_tick` at
    /// which a sample of that epoch has been seen (lockstep: the sim waits there for it).
    /// Activating a detached group attaches it again.
    Activate = 1,
    /// Stop waiting for group `group` (its controller is down: a restart's backoff, a lost
    /// link): lockstep goes on without it, its robots held stopped by the watchdog, until an
    /// epoch of that group is activated. `epoch` is the epoch that went down, in charge or
    /// pending (a restart that died before it took over; 0: any).
    Detach = 2,
}

/// Manager → sim.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("fleet::ControlRequest")]
pub struct ControlRequest {
    pub schema_version: u32,
    /// A [`ControlKind`] word.
    pub kind: u32,
    pub epoch: u32,
    /// The group (its index in the fleet description's `groups`) the request is about.
    pub group: u32,
    pub not_before_tick: u64,
    /// Increases with every request, so a repeated sample is not applied twice.
    pub request_id: u64,
}

/// Bytes of a handover's state-format name.
pub const STATE_FORMAT_LEN: usize = 64;

/// User header of a handover sample: the old controller's own state, frozen as opaque bytes
/// in the `[u8]` payload, for a new controller of the same state format (name and version) to
/// thaw. A controller of another format rebuilds its state from the measured state instead.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::HandoverHeader")]
pub struct HandoverHeader {
    pub schema_version: u32,
    /// The epoch that froze this state.
    pub from_epoch: u32,
    pub layout_fingerprint: u64,
    /// The last tick the freezing controller processed.
    pub tick: u64,
    pub robot_count: u32,
    /// The version of the state format, as its controller numbers it.
    pub state_version: u32,
    /// Bytes of state in the payload.
    pub state_len: u64,
    /// The state format's name (UTF-8, NUL-padded), e.g. `fleet-builtin`.
    pub state_format: [u8; STATE_FORMAT_LEN],
}

impl Default for HandoverHeader {
    fn default() -> Self {
        Self {
            schema_version: SCHEMA_VERSION,
            from_epoch: 0,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            tick: 0,
            robot_count: 0,
            state_version: 0,
            state_len: 0,
            state_format: [0; STATE_FORMAT_LEN],
        }
    }
}

impl HandoverHeader {
    /// The state format's name (lossy if it is not UTF-8).
    pub fn state_format(&self) -> String {
        let end = self
            .state_format
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(STATE_FORMAT_LEN);
        String::from_utf8_lossy(&self.state_format[..end]).into_owned()
    }

    /// `format` in a NUL-padded field; `None` if it does not fit.
    pub fn format_field(format: &str) -> Option<[u8; STATE_FORMAT_LEN]> {
        let mut field = [0u8; STATE_FORMAT_LEN];
        if format.len() > STATE_FORMAT_LEN || format.as_bytes().contains(&0) {
            return None;
        }
        field[..format.len()].copy_from_slice(format.as_bytes());
        Some(field)
    }
}

/// Length of the text fields of a swap request or reply.
pub const SWAP_TEXT_LEN: usize = 2048;

/// Bytes of a group's name in a swap request (names are at most 32 ASCII characters).
pub const GROUP_NAME_LEN: usize = 64;

/// `fleet swap` → manager: start a controller with these settings and hand control to it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::SwapRequest")]
pub struct SwapRequest {
    pub schema_version: u32,
    /// Bytes used in `controller` (0: keep the run's controller settings).
    pub controller_len: u32,
    /// Bytes used in `sets` (newline-separated `KEY=VALUE` lines).
    pub sets_len: u32,
    /// Bytes used in `command` (0: keep the program of the epoch in charge).
    pub command_len: u32,
    /// TOML text of a `[controller]` table that replaces the run's (`fleet swap --scenario
    /// FILE`: the client reads and checks the file and sends this, so the manager never reads
    /// a user's file during a run); `[controller]` alone means the defaults.
    pub controller: [u8; SWAP_TEXT_LEN],
    pub sets: [u8; SWAP_TEXT_LEN],
    /// The program to swap to, as a JSON array of its words (absolute paths, resolved by the
    /// client), or the JSON string `"builtin"` for the built-in controller.
    pub command: [u8; SWAP_TEXT_LEN],
    /// Bytes used in `group` (0: the run's only group; refused when the run has several).
    pub group_len: u32,
    /// The name of the group to swap (`fleet swap --group NAME`).
    pub group: [u8; GROUP_NAME_LEN],
}

impl SwapRequest {
    /// The group the request names (`None`: it names none).
    pub fn group_name(&self) -> Option<String> {
        let len = (self.group_len as usize).min(GROUP_NAME_LEN);
        (len > 0).then(|| String::from_utf8_lossy(&self.group[..len]).into_owned())
    }

    /// Names the group to swap; a name that does not fit is refused, never cut.
    pub fn set_group(&mut self, name: &str) -> Result<(), TextTooLong> {
        if name.len() > GROUP_NAME_LEN {
            return Err(TextTooLong { len: name.len() });
        }
        self.group = [0; GROUP_NAME_LEN];
        self.group[..name.len()].copy_from_slice(name.as_bytes());
        self.group_len = name.len() as u32;
        Ok(())
    }
}

/// Manager → `fleet swap`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("fleet::SwapReply")]
pub struct SwapReply {
    pub schema_version: u32,
    /// The [`crate::swap_verdict::SwapVerdict`], as its `to_wire` value.
    pub verdict: u32,
    pub from_epoch: u32,
    pub to_epoch: u32,
    pub at_tick: u64,
    pub message_len: u32,
    pub _reserved: u32,
    pub message: [u8; SWAP_TEXT_LEN],
}

/// A text that does not fit a [`SWAP_TEXT_LEN`] field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{len} bytes do not fit the {SWAP_TEXT_LEN}-byte limit of a swap's text")]
pub struct TextTooLong {
    pub len: usize,
}

/// Copies `text` into a fixed buffer and returns the bytes used; a text that does not fit is
/// refused, never cut (a cut setting would be a different setting).
pub fn put_text(buffer: &mut [u8; SWAP_TEXT_LEN], text: &str) -> Result<u32, TextTooLong> {
    if text.len() > SWAP_TEXT_LEN {
        return Err(TextTooLong { len: text.len() });
    }
    buffer[..text.len()].copy_from_slice(text.as_bytes());
    Ok(text.len() as u32)
}

/// Copies a message for a human into a fixed buffer, shortened visibly if it is too long (it
/// then ends in "…" and says so); returns the bytes used.
pub fn put_message(buffer: &mut [u8; SWAP_TEXT_LEN], text: &str) -> u32 {
    if let Ok(n) = put_text(buffer, text) {
        return n;
    }
    const CUT: &str = " … (message shortened)";
    let mut end = SWAP_TEXT_LEN - CUT.len();
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let shortened = format!("{}{CUT}", &text[..end]);
    put_text(buffer, &shortened).expect("shortened to fit")
}

/// The text in a fixed buffer (lossy if it is not UTF-8).
pub fn get_text(buffer: &[u8; SWAP_TEXT_LEN], len: u32) -> String {
    String::from_utf8_lossy(&buffer[..(len as usize).min(SWAP_TEXT_LEN)]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, size_of};

    /// The layouts are the contract with other builds: pin them.
    #[test]
    fn layouts_are_pinned() {
        assert_eq!(
            (size_of::<RobotState>(), align_of::<RobotState>()),
            (136, 8)
        );
        assert_eq!(
            (size_of::<RobotCommand>(), align_of::<RobotCommand>()),
            (56, 8)
        );
        assert_eq!(
            (size_of::<StateHeader>(), align_of::<StateHeader>()),
            (104, 8)
        );
        assert_eq!(
            (size_of::<CommandHeader>(), align_of::<CommandHeader>()),
            (40, 8)
        );
        assert_eq!(
            (
                size_of::<DescriptionHeader>(),
                align_of::<DescriptionHeader>()
            ),
            (24, 8)
        );
        assert_eq!((size_of::<RunStatus>(), align_of::<RunStatus>()), (360, 8));
        assert_eq!(
            (size_of::<ControlRequest>(), align_of::<ControlRequest>()),
            (32, 8)
        );
        assert_eq!(
            (size_of::<HandoverHeader>(), align_of::<HandoverHeader>()),
            (104, 8)
        );
        assert_eq!(
            size_of::<SwapRequest>(),
            16 + 3 * SWAP_TEXT_LEN + 4 + GROUP_NAME_LEN
        );
        assert_eq!(size_of::<SwapReply>(), 32 + SWAP_TEXT_LEN);
    }

    #[test]
    fn text_fields_round_trip_and_cut_at_character_boundaries() {
        let mut b = [0u8; SWAP_TEXT_LEN];
        let n = put_text(&mut b, "controller.parking.k1=0.8").unwrap();
        assert_eq!(get_text(&b, n), "controller.parking.k1=0.8");
        let exact = "x".repeat(SWAP_TEXT_LEN);
        assert_eq!(put_text(&mut b, &exact), Ok(SWAP_TEXT_LEN as u32));
        // One byte over is refused, not cut.
        let long = "é".repeat(SWAP_TEXT_LEN / 2) + "x";
        assert_eq!(
            put_text(&mut b, &long),
            Err(TextTooLong {
                len: SWAP_TEXT_LEN + 1
            })
        );
        // A message is shortened visibly, at a character boundary.
        let n = put_message(&mut b, &long);
        let m = get_text(&b, n);
        assert!(
            n as usize <= SWAP_TEXT_LEN && m.ends_with("(message shortened)"),
            "{m}"
        );
        let kept = m.trim_end_matches(" … (message shortened)");
        assert!(kept.chars().all(|c| c == 'é'), "{m}");
    }

    #[test]
    fn status_words_round_trip() {
        fn round_trip<E: Copy + PartialEq + std::fmt::Debug>(
            all: &[E],
            word: impl Fn(E) -> u32,
            from_wire: impl Fn(u32) -> Option<E>,
        ) {
            for (i, &v) in all.iter().enumerate() {
                assert_eq!(from_wire(word(v)), Some(v));
                assert!(
                    all[..i].iter().all(|&u| word(u) < word(v)),
                    "{v:?} out of order"
                );
            }
            assert_eq!(from_wire(99), None);
        }
        round_trip(RobotStatus::ALL, |v| v as u32, RobotStatus::from_wire);
        assert_eq!(RobotStatus::ALL.len(), 4);
        round_trip(TaskStatus::ALL, |v| v as u32, TaskStatus::from_wire);
        assert_eq!(TaskStatus::ALL, [TaskStatus::Active, TaskStatus::Done]);
        round_trip(TaskPhase::ALL, |v| v as u32, TaskPhase::from_wire);
        round_trip(RunPhase::ALL, |v| v as u32, RunPhase::from_wire);
        assert_eq!(RunPhase::ALL.len(), 4);
        round_trip(WaitReason::ALL, |v| v as u32, WaitReason::from_wire);
        assert_eq!(WaitReason::ALL.len(), 6);
        round_trip(Refusal::ALL, |v| v as u32, Refusal::from_wire);
        assert_eq!(Refusal::ALL.len(), 6);
        round_trip(ControlKind::ALL, |v| v as u32, ControlKind::from_wire);
        assert_eq!(TaskStatus::of(true), TaskStatus::Done);
        assert_eq!(TaskStatus::of(false), TaskStatus::Active);
    }

    #[test]
    fn another_builds_wire_is_named() {
        assert_eq!(check_wire(SCHEMA_VERSION, LAYOUT_FINGERPRINT), Ok(()));
        let e = check_wire(SCHEMA_VERSION + 1, LAYOUT_FINGERPRINT).unwrap_err();
        let wanted = format!("schema version {}", SCHEMA_VERSION + 1);
        assert!(e.to_string().contains(&wanted), "{e}");
        let e = check_wire(SCHEMA_VERSION, 1).unwrap_err();
        assert!(
            e.to_string().contains("fingerprint is 0x0000000000000001"),
            "{e}"
        );
    }

    #[test]
    fn a_state_format_name_fits_or_is_refused() {
        let field = HandoverHeader::format_field("fleet-builtin").unwrap();
        let h = HandoverHeader {
            schema_version: SCHEMA_VERSION,
            from_epoch: 1,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            tick: 0,
            robot_count: 0,
            state_version: 1,
            state_len: 0,
            state_format: field,
        };
        assert_eq!(h.state_format(), "fleet-builtin");
        assert!(HandoverHeader::format_field(&"x".repeat(STATE_FORMAT_LEN + 1)).is_none());
        assert!(HandoverHeader::format_field("a\0b").is_none());
    }
}
