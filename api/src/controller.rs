//! The trait a controller implements, and the name and version of the state it hands over.

use crate::tick::Tick;
use crate::wire::RobotCommand;

/// The name and version of a controller's frozen state: a successor thaws it only if both
/// are the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateFormat {
    /// At most 64 bytes of UTF-8, no NUL.
    pub name: &'static str,
    pub version: u32,
}

/// A fleet controller.
pub trait Controller {
    /// One tick: fill `commands`, one per robot of the group: `commands[j]` drives robot
    /// `tick.group.robots[j]` (whose state is `tick.states[tick.group.robots[j]]`); each
    /// preset to a stop.
    fn step(&mut self, tick: &Tick, commands: &mut [RobotCommand]);

    /// The format of [`freeze`](Self::freeze)'s bytes; `None`: nothing to hand over.
    fn state_format(&self) -> Option<StateFormat> {
        None
    }

    /// This controller's own state as bytes, as of the last tick it stepped, for a successor
    /// of the same [`StateFormat`].
    fn freeze(&self) -> Vec<u8> {
        Vec::new()
    }

    /// Takes over a predecessor's frozen state (always of this controller's format and
    /// version); `false` if the bytes cannot be used, and then [`rebuild`](Self::rebuild) is
    /// called instead.
    fn thaw(&mut self, _bytes: &[u8]) -> bool {
        false
    }

    /// Taking over mid-run without a predecessor's state: rebuild it from the measured state
    /// of `tick` (the first tick this controller will step).
    fn rebuild(&mut self, _tick: &Tick) {}
}
