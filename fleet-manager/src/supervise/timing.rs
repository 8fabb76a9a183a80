//! The supervisor's time rules, one set for `fleet run` and for `fleet join` (which applies
//! the same rules to the controllers it runs for a remote group).

use std::time::Duration;

/// How long a child asked to stop (SIGTERM to its process group) has before it is killed:
/// the sim writes its results in that time, which for a large fleet takes seconds.
pub const STOP_GRACE: Duration = Duration::from_secs(10);

/// How long a controller may go without answering, alive, before it is taken for hung: the
/// sim's watchdog holding its group this long (`fleet run`), or no command while states keep
/// arriving (`fleet join`). In lockstep the sim's own wait has already taken
/// `lockstep-timeout` by then.
pub const HUNG_AFTER: Duration = Duration::from_secs(1);

/// How often the processes that left a child's process group are looked for (see
/// [`crate::strays`]).
pub const STRAY_SWEEP_EVERY: Duration = Duration::from_secs(1);

/// An active controller that exited with 0 is held this long for the sim's word that it was
/// asked to (the end of the run, or a swap that retired it); the sim says so before the state
/// that makes the controller exit, so the word is normally there at the next poll.
pub const EXIT_ZERO_HOLD: Duration = Duration::from_secs(2);
