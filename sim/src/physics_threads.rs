//! How many worker threads rapier's step runs on (`[timing] physics-threads`), and the pool
//! that gives it them. Only with the crate's `parallel` feature (off by default: it measured
//! ~20% slower on 2 cores, BENCHMARKS.md "Physics in contact") does rapier step on rayon;
//! without a pool of its own a world would then run on rayon's global pool (one thread per
//! CPU), so every world gets one. Without the feature the step runs on the sim's own thread.

#[cfg(feature = "parallel")]
use fleet_protocol::scenario::Mode;
use fleet_protocol::scenario::Timing;
use rapier2d::prelude::PhysicsWorld;
use tracing::warn;

/// Whether this build steps on worker threads (the `parallel` feature): without it
/// `physics-threads` is ignored (`fleet check` can say so).
pub const HAS_WORKERS: bool = cfg!(feature = "parallel");

/// The worker count for `timing`: `physics-threads` if set, else the rule by mode (0 = auto).
#[cfg(feature = "parallel")]
pub fn workers(timing: &Timing) -> usize {
    match timing.physics_threads {
        0 => by_mode(timing),
        n => n as usize,
    }
}

/// Built without `parallel`, one: the step runs on the sim's own thread. A `physics-threads`
/// above 1 is valid in a scenario, so it is not an error: warned about once and ignored.
#[cfg(not(feature = "parallel"))]
pub fn workers(timing: &Timing) -> usize {
    static WARNED: std::sync::Once = std::sync::Once::new();
    if timing.physics_threads > 1 {
        WARNED.call_once(|| {
            warn!(
                "timing.physics-threads = {} ignored: this build has no physics worker threads \
                 (build with --features fleet-manager/parallel); stepping on the sim's thread",
                timing.physics_threads
            )
        });
    }
    1
}

/// The automatic worker count: two where physics is the only work while it runs (serial
/// lockstep: the controller waits for the state), one where the other core belongs to the
/// controller, computing at the same time (realtime, pipelined lockstep). Never more than the
/// CPUs the sim may run on (`available_parallelism` reads its affinity: `fleet run --pin same`
/// or `split` gives it one core, so one worker).
#[cfg(feature = "parallel")]
fn by_mode(timing: &Timing) -> usize {
    let wanted = match (timing.mode, timing.pipeline) {
        (Mode::Lockstep, false) => 2,
        _ => 1,
    };
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    wanted.min(cpus)
}

/// Gives `world` a pool of `count` workers (at least one). A pool that cannot be started (the
/// system refuses threads) is logged and replaced by a one-worker pool.
#[cfg(feature = "parallel")]
pub fn configure(world: &mut PhysicsWorld, count: usize) {
    let count = count.max(1);
    if let Err(e) = world.configure_thread_pool(count) {
        warn!("cannot start {count} physics worker threads ({e}); stepping on one");
        if let Err(e) = world.configure_thread_pool(1) {
            warn!("cannot start a physics worker thread either ({e}): rayon's global pool steps");
        }
    }
}

/// Built without rapier's `parallel` feature, the step runs on the caller's thread.
#[cfg(not(feature = "parallel"))]
pub fn configure(_world: &mut PhysicsWorld, _count: usize) {}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet_protocol::scenario::Mode;

    fn timing(mode: Mode, pipeline: bool, physics_threads: u32) -> Timing {
        Timing {
            physics_hz: 200,
            control_hz: 50,
            mode,
            command_timeout: 0.1,
            lockstep_timeout: 5.0,
            pipeline,
            physics_threads,
        }
    }

    #[cfg(feature = "parallel")]
    #[test]
    fn a_set_count_is_kept_and_zero_is_chosen_by_mode() {
        assert_eq!(workers(&timing(Mode::Realtime, false, 3)), 3);
        assert_eq!(workers(&timing(Mode::Lockstep, false, 1)), 1);
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(workers(&timing(Mode::Lockstep, false, 0)), 2.min(cpus));
        assert_eq!(workers(&timing(Mode::Lockstep, true, 0)), 1);
        assert_eq!(workers(&timing(Mode::Realtime, false, 0)), 1);
    }

    #[cfg(not(feature = "parallel"))]
    #[test]
    fn without_the_feature_every_count_is_one() {
        for n in [0, 1, 2, 64] {
            assert_eq!(workers(&timing(Mode::Lockstep, false, n)), 1);
            assert_eq!(workers(&timing(Mode::Realtime, false, n)), 1);
        }
    }
}
