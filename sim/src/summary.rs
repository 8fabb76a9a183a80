//! The run's `summary.json`, from what the loop measured.

use fleet_protocol::results::{
    EndReason, GroupResult, Percentiles, RobotResult, Summary, SwapRecord, WorldLayout,
};
use fleet_protocol::scenario::{ResolvedScenario, Task};
use fleet_protocol::wire::RobotState;

use crate::intake::{Counters, GroupGate};
use crate::record::TaskTracker;
use crate::reference::{TaskReferences, TrackingError};
use crate::timings::Timings;
use crate::world::FleetWorld;

/// What the run measured, as the loop hands it over at the end.
pub struct Measured<'a> {
    pub scenario: &'a ResolvedScenario,
    pub world: &'a FleetWorld,
    /// The last states published.
    pub states: &'a [RobotState],
    pub tracker: &'a TaskTracker,
    pub references: &'a TaskReferences,
    pub counters: &'a Counters,
    /// `[noise]`'s dropped commands (None: its link is off).
    pub commands_dropped: Option<u64>,
    pub swaps: &'a [SwapRecord],
    /// Each group's gate at the end (its epochs), by group index.
    pub gates: &'a [GroupGate<iceoryx2::identifiers::UniquePublisherId>],
    /// Sorted in place for their percentiles.
    pub timings: &'a mut Timings,
    pub ticks: u64,
    pub wall_s: f64,
    pub ended_by: EndReason,
}

/// The sim's summary: every field it measured. The manager's own fields
/// (`controller_restarts`, `resources`, the swaps' programs) are left to it.
pub fn summarise(mut m: Measured<'_>) -> Summary {
    let Measured {
        scenario: s,
        states,
        tracker,
        ticks,
        wall_s: wall,
        ended_by,
        ..
    } = m;
    let sim_time = ticks as f64 * s.timing.control_dt();
    let group_of = s.group_of_robots();
    let per_robot: Vec<RobotResult> = s
        .robots
        .iter()
        .zip(states)
        .enumerate()
        .map(|(i, (spec, st))| {
            let goal = spec.task.final_goal();
            let d = st.theta - goal.theta;
            let done_at_s = tracker.done_at(i);
            let tracks = !matches!(spec.task, Task::Park { .. });
            let stats = tracker.tracking(i);
            let only_tracking = |x: f64| tracks.then_some(x);
            let claimed = |x: f64| (tracks && stats.samples > 0).then_some(x);
            let refereed = m.references.error(i);
            let path_length = m.references.path_length(i);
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
                claimed_done_at_s: tracker.claimed_at(i),
                tracking_rms_m: refereed.map(TrackingError::rms),
                tracking_max_m: refereed.map(|e| e.max),
                tracking_final_m: refereed.map(|e| e.last),
                path_progress_m: m.references.progress(i),
                path_length_m: path_length,
                claimed_tracking_rms_m: claimed(stats.rms()),
                claimed_tracking_max_m: claimed(stats.max),
                reference_duration_s: m.references.duration(i),
                max_cmd_v: only_tracking(stats.max_cmd_v),
                max_cmd_omega: only_tracking(stats.max_cmd_omega),
                collisions: m.world.contacts().collisions(i),
                min_clearance_m: m.world.contacts().min_clearance(i),
                group: s.groups[group_of[i]].name.clone(),
            }
        })
        .collect();
    let c = m.counters;
    let round_trip_us = Percentiles::of(&mut m.timings.round_trip_us);
    let controller_us = Percentiles::of(&mut m.timings.controller_us);
    let groups = group_results(&mut m, &per_robot, (round_trip_us, controller_us));
    let (tracking_rms_m, tracking_max_m) = tracking_over(m.references, 0..s.robots.len());
    Summary {
        scenario: s.name.clone(),
        robots: s.robots.len(),
        mode: s.timing.mode.as_str().to_owned(),
        pipeline: s.timing.pipeline,
        physics_hz: s.timing.physics_hz,
        control_hz: s.timing.control_hz,
        ticks,
        sim_time_s: sim_time,
        wall_time_s: wall,
        realtime_factor: if wall > 0.0 { sim_time / wall } else { 0.0 },
        deadline_misses: c.deadline_misses,
        sim_overruns: c.sim_overruns,
        // Located by the loop (`late.rs`), which fills them in.
        first_deadline_miss: None,
        last_deadline_miss: None,
        first_sim_overrun: None,
        last_sim_overrun: None,
        watchdog_stops: c.watchdog_stops,
        commands_rejected: c.commands_rejected,
        commands_clamped: c.commands_clamped,
        noise: s.noise.filter(|n| n.is_on()),
        commands_dropped: s
            .noise
            .is_some_and(|n| n.is_on())
            .then(|| m.commands_dropped.unwrap_or(0)),
        samples_ignored: c.ignored,
        swaps: m.swaps.to_vec(),
        controller_restarts: None,
        joins_refused: None,
        groups,
        round_trip_us,
        tick_jitter_us: Percentiles::of(&mut m.timings.tick_jitter_us),
        sim_us: Percentiles::of(&mut m.timings.sim_us),
        controller_us,
        collisions: m.world.contacts().total(),
        tracking_rms_m,
        tracking_max_m,
        resources: None,
        all_done: per_robot.iter().all(|r| r.done),
        ended_by,
        recording: None,
        world: Some(WorldLayout {
            size: s.world.size,
            obstacles: s.world.obstacles.clone(),
        }),
        per_robot,
    }
}

/// Each group's share: its robots, host, epochs, misses, watchdog stops, tasks done, and the
/// percentiles of its answers (with one group, the run's `totals`: round trip, controller).
fn group_results(
    m: &mut Measured<'_>,
    per_robot: &[RobotResult],
    totals: (Percentiles, Percentiles),
) -> Vec<GroupResult> {
    let s = m.scenario;
    s.groups
        .iter()
        .enumerate()
        .map(|(g, group)| {
            let counters = m.counters.groups.get(g).copied().unwrap_or_default();
            let (round_trip_us, controller_us) = match m.timings.groups.get_mut(g) {
                Some(t) => (
                    Percentiles::of(&mut t.round_trip_us),
                    Percentiles::of(&mut t.controller_us),
                ),
                None => totals,
            };
            let (tracking_rms_m, tracking_max_m) =
                tracking_over(m.references, group.robots.iter().copied());
            GroupResult {
                name: group.name.clone(),
                robots: group.robots.clone(),
                host: group.host.as_str().to_owned(),
                epochs: m
                    .gates
                    .get(g)
                    .map(|gate| gate.epochs.clone())
                    .unwrap_or_default(),
                deadline_misses: counters.deadline_misses,
                watchdog_stops: counters.watchdog_stops,
                tasks_done: group.robots.iter().filter(|&&r| per_robot[r].done).count(),
                round_trip_us,
                controller_us,
                tracking_rms_m,
                tracking_max_m,
                program: None,
                programs: None,
                restarts: None,
                remote: None,
            }
        })
        .collect()
}

/// The referee's tracking error over the tracking robots among `robots`: (RMS, max), or
/// (None, None) if none of them tracks.
fn tracking_over(
    references: &TaskReferences,
    robots: impl Iterator<Item = usize>,
) -> (Option<f64>, Option<f64>) {
    let errors: Vec<&TrackingError> = robots.filter_map(|i| references.error(i)).collect();
    if errors.is_empty() {
        return (None, None);
    }
    let all = TrackingError::combine(errors);
    (Some(all.rms()), Some(all.max))
}
