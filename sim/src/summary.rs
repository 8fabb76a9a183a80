//! The run's `summary.json`, from what the loop measured.

use fleet_protocol::results::{Percentiles, RobotResult, Summary, WorldLayout};
use fleet_protocol::scenario::{ResolvedScenario, Task};
use fleet_protocol::wire::RobotState;

use crate::intake::Intake;

pub fn summarise(
    s: &ResolvedScenario,
    states: &[RobotState],
    intake: &mut Intake,
    ticks: u64,
    wall: f64,
    ended_by: &str,
) -> Summary {
    let sim_time = ticks as f64 * s.timing.control_dt();
    let per_robot: Vec<RobotResult> = s
        .robots
        .iter()
        .zip(states)
        .map(|(spec, st)| {
            let goal = spec.task.final_goal();
            let d = st.theta - goal.theta;
            let done_at_s = intake.tracker.done_at(spec.id);
            let tracks = !matches!(spec.task, Task::Park { .. });
            let stats = intake.tracker.tracking(spec.id);
            let only_tracking = |x: f64| tracks.then_some(x);
            let heading_error = if spec.task.ends_parked() {
                d.sin().atan2(d.cos()).abs()
            } else {
                0.0
            };
            RobotResult {
                id: spec.id,
                task: spec.task.kind().to_owned(),
                start: spec.start.to_array(),
                goal: goal.to_array(),
                final_pose: [st.x, st.y, st.theta],
                position_error_m: (st.x - goal.x).hypot(st.y - goal.y),
                heading_error_rad: heading_error,
                done: done_at_s.is_some(),
                done_at_s,
                claimed_done_at_s: intake.tracker.claimed_at(spec.id),
                tracking_rms_m: only_tracking(stats.rms()),
                tracking_max_m: only_tracking(stats.max),
                reference_duration_s: only_tracking(stats.reference_duration),
                max_cmd_v: only_tracking(stats.max_cmd_v),
                max_cmd_omega: only_tracking(stats.max_cmd_omega),
                // Filled in from the world's contact log (issue 12, in progress).
                collisions: 0,
                min_clearance_m: None,
            }
        })
        .collect();
    let c = &intake.counters;
    Summary {
        scenario: s.name.clone(),
        robots: s.robots.len(),
        mode: s.timing.mode.as_str().to_owned(),
        physics_hz: s.timing.physics_hz,
        control_hz: s.timing.control_hz,
        ticks,
        sim_time_s: sim_time,
        wall_time_s: wall,
        realtime_factor: if wall > 0.0 { sim_time / wall } else { 0.0 },
        deadline_misses: c.deadline_misses,
        sim_overruns: c.sim_overruns,
        watchdog_stops: c.watchdog_stops,
        commands_rejected: c.commands_rejected,
        commands_clamped: c.commands_clamped,
        samples_ignored: c.ignored,
        swaps: intake.swaps.clone(),
        controller_restarts: 0,
        round_trip_us: Percentiles::of(&mut intake.rtt_us),
        tick_jitter_us: Percentiles::default(),
        // Measured by the loop (issue 12, in progress).
        physics_us: Percentiles::default(),
        controller_us: Percentiles::default(),
        collisions: 0,
        resources: None,
        all_done: per_robot.iter().all(|r| r.done),
        ended_by: ended_by.to_owned(),
        recording: None,
        world: Some(WorldLayout {
            size: s.world.size,
            obstacles: s.world.obstacles.clone(),
        }),
        per_robot,
    }
}
