//! Applying an admitted command sample of a controller group: each command through the guard
//! to its robot's wheels, the controller's report noted, the group's watchdog fed, the round
//! trip and the controller's own time measured.

use fleet_protocol::clock::monotonic_ns;
use fleet_protocol::results::CommandJump;
use fleet_protocol::scenario::ResolvedScenario;
use fleet_protocol::wire::{CommandHeader, RobotCommand};

use crate::answer::Said;
use crate::guard::{self, Verdict};
use crate::intake::Counters;
use crate::noise::link::{Delivery, Link};
use crate::record::{Applied, TaskTracker};
use crate::timings::{Stamps, Timings};
use crate::watchdog::Watchdog;
use crate::world::FleetWorld;

/// The parts an admitted sample acts on.
pub struct Applying<'r> {
    pub s: &'r ResolvedScenario,
    /// `[noise]`'s latency and drops (None: every command applied as it comes).
    pub link: Option<&'r mut Link>,
    pub world: &'r mut FleetWorld,
    pub applied: &'r mut [Applied],
    pub watchdog: &'r mut Watchdog,
    pub tracker: &'r mut TaskTracker,
    pub counters: &'r mut Counters,
    pub timings: &'r mut Timings,
}

impl Applying<'_> {
    /// Applies one admitted sample of group `g`: command j to robot `groups[g].robots[j]`,
    /// through the guard to the wheels, the controller's report noted, the group's watchdog
    /// fed, the round trip measured. With `[noise]`'s link, each command first goes through
    /// it: delayed, or dropped (the robot keeps its command; dropped for longer than the
    /// command timeout in a row, the watchdog stops it). Returns the largest change of
    /// command.
    pub fn apply(
        &mut self,
        g: usize,
        h: &CommandHeader,
        payload: &[RobotCommand],
        stamps: Stamps,
    ) -> CommandJump {
        let t = h.tick as f64 * self.s.timing.control_dt();
        let mut jump = CommandJump::default();
        let dt = self.s.timing.control_dt();
        for (cmd, &i) in payload.iter().zip(&self.s.groups[g].robots) {
            let cmd: RobotCommand = match self.link.as_deref_mut() {
                None => *cmd,
                Some(link) => match link.pass(i, h.tick, *cmd) {
                    Delivery::Apply(delivered) => {
                        self.watchdog.release(i);
                        delivered
                    }
                    Delivery::NotYet => continue,
                    Delivery::Dropped => {
                        let starved = link.dropped_in_a_row(i) as f64 * dt;
                        if starved > self.s.timing.command_timeout {
                            self.watchdog
                                .hold(i, g, self.world, self.applied, self.counters);
                        }
                        continue;
                    }
                },
            };
            let cmd = &cmd;
            let spec = &self.s.robots[i];
            let ((v, omega), verdict) = guard::check(cmd, &spec.params);
            match verdict {
                Verdict::Applied => {}
                Verdict::Rejected => self.counters.commands_rejected += 1,
                Verdict::Clamped => self.counters.commands_clamped += 1,
            }
            let said = Said::decode(cmd);
            let before = self.applied[i];
            jump.v = jump.v.max((v - before.v).abs());
            jump.omega = jump.omega.max((omega - before.omega).abs());
            self.world.set_command(i, v, omega);
            self.applied[i] = Applied {
                v,
                omega,
                reference: said.reference,
            };
            self.tracker.report_command(i, &said, &self.applied[i], t);
        }
        self.watchdog.fed(g);
        self.timings
            .answer(g, stamps, h.sent_at_ns, monotonic_ns(), h.compute_ns);
        jump
    }
}
