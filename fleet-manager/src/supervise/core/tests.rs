//! Each transition of the core, without a process: events in, actions out, the time given.

use std::time::{Duration, Instant};

use fleet_protocol::scenario::RestartPolicy;
use fleet_protocol::wire::Refusal;

use super::*;
use crate::supervise::timing::{EXIT_ZERO_HOLD, HUNG_AFTER};

const STARTUP: Duration = Duration::from_secs(5);

fn rules(max_restarts: u32) -> Rules {
    Rules {
        restart: RestartPolicy::OnFailure,
        max_restarts,
        backoff: 0.5,
        startup_timeout: STARTUP,
    }
}

/// A group whose epoch 1 is in charge, the sim applying it.
fn running(max_restarts: u32) -> (GroupCore, Instant) {
    let t0 = Instant::now();
    let mut core = GroupCore::new(rules(max_restarts));
    core.on(t0, Event::Started { epoch: 1 });
    core.on(t0, seen(1, false));
    assert_eq!(core.poll(t0, false), vec![]);
    (core, t0)
}

fn seen(sim_active: u32, watchdog: bool) -> Event {
    Event::Status(Seen {
        sim_active,
        watchdog,
        run_ending: false,
        tick: 40,
    })
}

/// A group whose epoch 1 crashed, restarted as epoch 2 after the backoff (not in charge yet).
fn restarting(max_restarts: u32) -> (GroupCore, Instant) {
    let (mut core, t0) = running(max_restarts);
    died(&mut core, t0, 1);
    core.poll(t0, false);
    core.poll(t0 + secs(1.0), false);
    standby(&mut core, t0 + secs(1.0), 2, Role::Restart);
    (core, t0)
}

/// The restart that is due: number `restart`, like `like`.
fn restart_due(like: u32, restart: u32) -> Vec<Action> {
    vec![Action::StartRestart { like, restart }]
}

/// A standby of `role` started under `epoch` at `at`.
fn standby(core: &mut GroupCore, at: Instant, epoch: u32, role: Role) {
    core.on(at, Event::StandbyStarted { epoch, role });
}

/// The controller of `epoch` exited with an error at `at`.
fn died(core: &mut GroupCore, at: Instant, epoch: u32) {
    core.on(
        at,
        Event::Exited {
            epoch,
            clean: false,
        },
    );
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

#[test]
fn a_crash_is_reported_and_restarted_after_the_backoff() {
    let (mut core, t0) = running(3);
    died(&mut core, t0, 1);
    let died = Action::ControllerFailed {
        epoch: 1,
        failure: Failure::Died,
        restarted: false,
    };
    assert_eq!(
        core.poll(t0, true),
        vec![
            died,
            Action::CleanDeadNodes { epoch: 1 },
            Action::Detach { epoch: 0 }
        ]
    );
    assert!(core.busy(), "no swap while it is down");
    assert_eq!(core.poll(t0 + secs(0.4), true), vec![], "the backoff runs");
    let due = core.poll(t0 + secs(0.6), true);
    assert_eq!(due, restart_due(1, 1));
    standby(&mut core, t0 + secs(0.6), 3, Role::Restart);
    core.on(t0 + secs(0.7), seen(3, false));
    let promoted = Action::Promote {
        from: 1,
        to: 3,
        tick: 40,
        role: Role::Restart,
    };
    assert_eq!(core.poll(t0 + secs(0.7), true), vec![promoted]);
    assert_eq!(
        (core.active, core.probation),
        (3, None),
        "a restart has no probation"
    );
}

#[test]
fn a_group_alone_is_not_detached_while_it_is_down() {
    let (mut core, t0) = running(1);
    died(&mut core, t0, 1);
    assert!(!core.poll(t0, false).contains(&Action::Detach { epoch: 0 }));
}

#[test]
fn the_backoff_doubles_per_restart_up_to_its_bound() {
    let (mut core, _) = running(100);
    assert_eq!(core.backoff(), secs(0.5));
    core.restarts = 3;
    assert_eq!(core.backoff(), secs(4.0));
    core.restarts = 99;
    assert_eq!(core.backoff(), secs(fleet_protocol::ranges::MAX_BACKOFF_S));
}

#[test]
fn with_no_restart_left_the_group_gives_up() {
    let (mut core, t0) = running(0);
    died(&mut core, t0, 1);
    let out = core.poll(t0, true);
    assert_eq!(out.last(), Some(&Action::GiveUp(GiveUp::ActiveFailed)));
    assert!(!out.contains(&Action::Detach { epoch: 0 }));
    let mut never = GroupCore::new(Rules {
        restart: RestartPolicy::Never,
        ..rules(5)
    });
    never.on(t0, Event::Started { epoch: 1 });
    never.on(
        t0,
        Event::Exited {
            epoch: 1,
            clean: false,
        },
    );
    assert_eq!(
        never.poll(t0, true).last(),
        Some(&Action::GiveUp(GiveUp::ActiveFailed))
    );
}

#[test]
fn a_hang_is_the_watchdog_held_past_the_hung_rule_then_killed() {
    let (mut core, t0) = running(1);
    core.on(t0, seen(1, true));
    assert_eq!(core.poll(t0, false), vec![]);
    assert_eq!(core.poll(t0 + HUNG_AFTER / 2, false), vec![], "not yet");
    core.on(t0, seen(1, false));
    assert_eq!(
        core.poll(t0 + HUNG_AFTER * 2, false),
        vec![],
        "it answered again"
    );
    core.on(t0, seen(1, true));
    let t1 = t0 + HUNG_AFTER * 3;
    assert_eq!(core.poll(t1, false), vec![], "held anew");
    let out = core.poll(t1 + HUNG_AFTER + secs(0.01), false);
    assert_eq!(out[0], Action::Kill { epoch: 1 });
    assert_eq!(
        out[1],
        Action::ControllerFailed {
            epoch: 1,
            failure: Failure::Hung,
            restarted: false
        }
    );
}

#[test]
fn the_watchdog_on_another_epoch_or_during_a_swap_is_no_hang() {
    let (mut core, t0) = running(1);
    core.on(t0, seen(2, true));
    core.poll(t0, false);
    assert_eq!(
        core.poll(t0 + HUNG_AFTER * 3, false),
        vec![],
        "the sim applies another"
    );
    standby(&mut core, t0, 2, Role::Cli);
    core.on(t0, seen(1, true));
    core.poll(t0, false);
    assert_eq!(
        core.poll(t0 + HUNG_AFTER * 3, false),
        vec![],
        "a swap in flight"
    );
}

#[test]
fn an_exit_zero_nobody_asked_for_fails_after_the_hold() {
    let (mut core, t0) = running(1);
    core.on(
        t0,
        Event::Exited {
            epoch: 1,
            clean: true,
        },
    );
    assert_eq!(
        core.poll(t0 + EXIT_ZERO_HOLD, false),
        vec![],
        "held for the sim's word"
    );
    let out = core.poll(t0 + EXIT_ZERO_HOLD + secs(0.01), false);
    let failed = Action::ControllerFailed {
        epoch: 1,
        failure: Failure::ExitZero { tick: 40 },
        restarted: false,
    };
    assert_eq!(out[0], failed);
}

#[test]
fn an_exit_zero_at_the_end_of_the_run_is_no_failure() {
    let (mut core, t0) = running(1);
    core.on(
        t0,
        Event::Exited {
            epoch: 1,
            clean: true,
        },
    );
    core.on(
        t0,
        Event::Status(Seen {
            sim_active: 1,
            watchdog: false,
            run_ending: true,
            tick: 9,
        }),
    );
    assert_eq!(core.poll(t0 + EXIT_ZERO_HOLD * 5, false), vec![]);
    assert_eq!(core.active, 1, "still the one in charge when the run ends");
}

#[test]
fn refused_samples_of_the_one_in_charge_end_the_run_at_once() {
    let (mut core, t0) = running(5);
    core.on(
        t0,
        Event::Refused {
            epoch: 1,
            refusal: Refusal::StaleTick,
        },
    );
    let failed = Action::ControllerFailed {
        epoch: 1,
        failure: Failure::Refused(Refusal::StaleTick),
        restarted: false,
    };
    assert_eq!(
        core.poll(t0, true),
        vec![
            Action::Kill { epoch: 1 },
            failed,
            Action::GiveUp(GiveUp::ActiveFailed)
        ]
    );
}

#[test]
fn a_swap_that_the_sim_switched_to_is_in_charge_and_on_probation() {
    let (mut core, t0) = running(1);
    standby(&mut core, t0, 2, Role::Cli);
    assert!(core.busy(), "one swap at a time");
    assert_eq!(core.poll(t0 + secs(1.0), false), vec![], "not switched yet");
    core.on(t0, seen(2, false));
    let t1 = t0 + secs(1.5);
    let promoted = Action::Promote {
        from: 1,
        to: 2,
        tick: 40,
        role: Role::Cli,
    };
    assert_eq!(core.poll(t1, false), vec![promoted]);
    assert_eq!(core.probation.map(|p| (p.from, p.epoch)), Some((1, 2)));
    core.poll(t1 + PROBATION, false);
    assert_eq!(core.probation, None, "past its probation");
    assert!(!core.busy());
}

#[test]
fn a_swap_that_fails_on_probation_is_rolled_back_to_the_program_it_replaced() {
    let (mut core, t0) = running(2);
    standby(&mut core, t0, 2, Role::Scripted(0));
    core.on(t0, seen(2, false));
    core.poll(t0, false);
    died(&mut core, t0, 2);
    let out = core.poll(t0 + secs(0.5), false);
    assert!(out.contains(&Action::RolledBack {
        epoch: 2,
        from: 1,
        after: secs(0.5),
        restarting: true
    }));
    let due = core.poll(t0 + secs(2.0), false);
    assert_eq!(due, restart_due(1, 1), "epoch 1's program");
}

#[test]
fn a_standby_that_dies_leaves_the_old_one_in_charge() {
    let (mut core, t0) = running(1);
    standby(&mut core, t0, 2, Role::Cli);
    died(&mut core, t0, 2);
    let failed = Action::StandbyFailed {
        epoch: 2,
        role: Role::Cli,
        why: StandbyFailure::Exited,
        active: 1,
    };
    assert_eq!(
        core.poll(t0, false),
        vec![Action::Activate { epoch: 1 }, failed]
    );
    assert_eq!((core.active, core.standby), (1, None));
}

#[test]
fn a_refused_standby_is_killed_and_the_old_one_stays() {
    let (mut core, t0) = running(1);
    standby(&mut core, t0, 2, Role::Scripted(3));
    core.on(
        t0,
        Event::Refused {
            epoch: 2,
            refusal: Refusal::Layout,
        },
    );
    let out = core.poll(t0, false);
    assert_eq!(out[0], Action::Kill { epoch: 2 });
    assert!(matches!(
        out[2],
        Action::StandbyFailed {
            why: StandbyFailure::Refused(Refusal::Layout),
            ..
        }
    ));
}

#[test]
fn a_standby_that_does_not_take_over_in_time_is_killed() {
    let (mut core, t0) = running(1);
    standby(&mut core, t0, 2, Role::Cli);
    assert_eq!(core.poll(t0 + STARTUP, false), vec![]);
    let out = core.poll(t0 + STARTUP + secs(0.01), false);
    assert_eq!(out[0], Action::Kill { epoch: 2 });
    assert!(matches!(
        out[2],
        Action::StandbyFailed {
            why: StandbyFailure::TimedOut,
            ..
        }
    ));
}

#[test]
fn a_failure_during_a_swap_abandons_the_standby() {
    let (mut core, t0) = running(1);
    standby(&mut core, t0, 2, Role::Cli);
    died(&mut core, t0, 1);
    let out = core.poll(t0, false);
    let abandoned = Action::StandbyAbandoned {
        epoch: 2,
        role: Role::Cli,
        active: 1,
    };
    assert_eq!(out.last(), Some(&abandoned));
    assert_eq!(core.standby, None);
}

#[test]
fn a_restart_that_dies_is_restarted_again_then_given_up() {
    let (mut core, t0) = restarting(2);
    died(&mut core, t0 + secs(1.1), 2);
    let out = core.poll(t0 + secs(1.1), false);
    let again = Action::ControllerFailed {
        epoch: 2,
        failure: Failure::Died,
        restarted: true,
    };
    assert!(out.contains(&again), "{out:?}");
    assert!(!out.iter().any(|a| matches!(a, Action::GiveUp(_))));
    let due = core.poll(t0 + secs(3.0), false);
    assert_eq!(due, restart_due(2, 2));
    standby(&mut core, t0 + secs(3.0), 3, Role::Restart);
    died(&mut core, t0 + secs(3.1), 3);
    let out = core.poll(t0 + secs(3.1), false);
    assert_eq!(out.last(), Some(&Action::GiveUp(GiveUp::RestartFailed)));
}

#[test]
fn a_restart_that_never_becomes_ready_or_is_refused_ends_the_run() {
    for (event, give_up) in [
        (None, GiveUp::RestartNeverReady { epoch: 2 }),
        (
            Some(Event::Refused {
                epoch: 2,
                refusal: Refusal::Schema,
            }),
            GiveUp::RestartRefused,
        ),
    ] {
        let (mut core, t0) = restarting(5);
        if let Some(e) = event {
            core.on(t0 + secs(1.0), e);
        }
        let out = core.poll(t0 + secs(1.0) + STARTUP * 2, false);
        assert_eq!(out.last(), Some(&Action::GiveUp(give_up)));
    }
}

/// A remote group: its join's first connection, then its link lost and the join back.
fn joined(max_restarts: u32) -> (GroupCore, Instant) {
    let t0 = Instant::now();
    let mut core = GroupCore::new(rules(max_restarts));
    assert_eq!(core.host_ready(), HostStart::First);
    core.on(t0, Event::Started { epoch: 2 });
    (core, t0)
}

#[test]
fn a_lost_link_detaches_the_group_and_a_rejoin_is_a_restart() {
    let (mut core, t0) = joined(1);
    let out = core.host_down(None, true);
    let failed = Action::ControllerFailed {
        epoch: 2,
        failure: Failure::Died,
        restarted: false,
    };
    assert_eq!(out, vec![failed, Action::Detach { epoch: 2 }]);
    assert!(core.busy());
    assert_eq!(core.host_down(None, true), vec![], "already down");
    assert_eq!(
        core.host_ready(),
        HostStart::Restart {
            like: 2,
            restart: 1
        }
    );
    core.on(t0, Event::Started { epoch: 3 });
    assert_eq!(
        core.host_down(Some(2), true),
        vec![],
        "an older epoch's word"
    );
    assert_eq!(
        core.host_down(Some(3), false).len(),
        2,
        "down, and no restart left"
    );
    assert_eq!(core.host_ready(), HostStart::NoMore);
}

#[test]
fn a_lost_link_with_no_restart_allowed_ends_the_run_and_abandons_a_swap() {
    let (mut core, t0) = joined(0);
    standby(&mut core, t0, 4, Role::Cli);
    let out = core.host_down(None, false);
    let abandoned = Action::StandbyAbandoned {
        epoch: 4,
        role: Role::Cli,
        active: 2,
    };
    assert_eq!(out.first(), Some(&abandoned));
    assert_eq!(out.last(), Some(&Action::GiveUp(GiveUp::ActiveFailed)));
}

#[test]
fn a_remote_standby_is_promoted_or_dropped_by_the_same_rules() {
    let (mut core, t0) = joined(1);
    standby(&mut core, t0, 4, Role::Scripted(0));
    core.on(t0, seen(4, true));
    let promoted = Action::Promote {
        from: 2,
        to: 4,
        tick: 40,
        role: Role::Scripted(0),
    };
    assert_eq!(core.poll_standby(t0, false), vec![promoted]);
    standby(&mut core, t0, 5, Role::Cli);
    died(&mut core, t0, 5);
    let out = core.poll_standby(t0, false);
    assert!(matches!(
        out[1],
        Action::StandbyFailed {
            epoch: 5,
            why: StandbyFailure::Exited,
            ..
        }
    ));
    assert_eq!(core.active, 4, "the one in charge stays");
}

#[test]
fn a_run_that_ends_during_a_swap_cuts_it_short() {
    let (mut core, t0) = running(1);
    assert_eq!(core.run_over(), None, "no swap in flight");
    standby(&mut core, t0, 2, Role::Cli);
    assert_eq!(
        core.run_over(),
        Some((2, 1)),
        "its epoch, and the one in charge"
    );
    assert_eq!(core.standby, None);
}
