//! The messages of a recording that Foxglove has no schema for: per-robot commands and status.
//! Their schemas are derived (protobuf), named after these structs.

use foxglove::Encode;

/// `/robots/commands`: what the sim applied to each robot at a tick.
#[derive(Debug, Clone, Encode)]
pub struct FleetCommands {
    pub tick: u64,
    pub sim_time: f64,
    pub commands: Vec<RobotCommandView>,
}

#[derive(Debug, Clone, Encode)]
pub struct RobotCommandView {
    pub robot: u32,
    /// Forward speed (m/s) and turn rate (rad/s) as applied, after the sim's guard.
    pub v: f64,
    pub omega: f64,
    /// Whether the robot follows a reference, and that reference point (m).
    pub has_reference: bool,
    pub ref_x: f64,
    pub ref_y: f64,
}

/// `/robots/status`: each robot's progress at a tick.
#[derive(Debug, Clone, Encode)]
pub struct FleetStatus {
    pub tick: u64,
    pub sim_time: f64,
    pub robots_done: u32,
    pub robots: Vec<RobotStatusView>,
    /// Robot–robot contact starts so far (summary.json's `collisions` at this tick).
    pub collisions: u64,
}

#[derive(Debug, Clone, Encode)]
pub struct RobotStatusView {
    pub robot: u32,
    /// "park", "trajectory" or "path".
    pub task: String,
    pub done: bool,
    /// "parking" or "tracking": the law that drives the robot now.
    pub phase: String,
    /// "ok", "stalled", "colliding" or "watchdog-stopped", as the sim sees the body.
    pub body: String,
    /// Distance to the task's final goal (m).
    pub distance_to_goal: f64,
    /// The distance to the task's published reference at this tick (m; 0 for a park task): to
    /// the reference at this time for a trajectory, to the path (cross-track) for a path — the
    /// referee's measure, shown at every tick (`summary.json` counts it only until the
    /// tracking part is over).
    pub tracking_error: f64,
    pub v: f64,
    pub omega: f64,
    /// Contact starts with another robot so far.
    pub collisions: u64,
    /// Smallest distance from its footprint to another robot's so far (m; absent alone).
    pub min_clearance: Option<f64>,
    /// The error the controller reports to its own reference point while it tracks (m; 0
    /// otherwise): its claim. Last, so the fields before keep their numbers.
    pub claimed_tracking_error: f64,
}
