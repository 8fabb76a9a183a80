//! The per-group gate, fed synthetic samples (publishers are plain numbers here).

use fleet_protocol::results::{CommandJump, Ignored};
use fleet_protocol::scenario::{parse, Overrides, ResolvedScenario};
use fleet_protocol::wire::{
    CommandHeader, ControlKind, ControlRequest, LAYOUT_FINGERPRINT, SCHEMA_VERSION,
};

use super::{Controlled, Counters, Due, Intake};

/// Ten robots: group 0 `left` has 0-5 (six), group 1 `right` has 6-9 (four).
fn two_groups() -> ResolvedScenario {
    let text = r#"
[scenario]
duration = 5.0
[world]
size = [40.0, 40.0]
[fleet]
count = 10
[[controllers]]
name = "left"
robots = ["0-5"]
[[controllers]]
name = "right"
robots = "rest"
"#;
    parse(text, "g.toml", "g", &Overrides::default()).unwrap()
}

fn header(epoch: u32, tick: u64, robots: usize) -> CommandHeader {
    CommandHeader {
        schema_version: SCHEMA_VERSION,
        epoch,
        layout_fingerprint: LAYOUT_FINGERPRINT,
        tick,
        robot_count: robots as u32,
        ..Default::default()
    }
}

const NOW: Due = Due {
    oldest: 0,
    takeover_at: None,
};

fn due(tick: u64) -> Due {
    Due {
        oldest: tick,
        takeover_at: Some(tick),
    }
}

fn request(kind: ControlKind, group: u32, epoch: u32, id: u64) -> ControlRequest {
    ControlRequest {
        schema_version: SCHEMA_VERSION,
        kind: kind as u32,
        epoch,
        group,
        not_before_tick: 0,
        request_id: id,
    }
}

/// Admits the sample (from publisher `origin`) on group `g`'s service.
fn offer(i: &mut Intake<'_, u32>, g: usize, h: CommandHeader, origin: u32, d: Due) -> bool {
    let mut ignored = Ignored::default();
    i.admit(g, &h, h.robot_count as usize, origin, d, &mut ignored)
}

#[test]
fn each_group_starts_under_its_own_epoch() {
    let s = two_groups();
    let i: Intake<'_, u32> = Intake::new(&s, 1);
    assert_eq!(i.groups.len(), 2);
    assert_eq!((i.groups[0].active_epoch, i.groups[1].active_epoch), (1, 2));
    assert_eq!((i.groups[0].robots, i.groups[1].robots), (6, 4));
    assert_eq!(&i.active_epochs()[..3], &[1, 2, 0]);
}

#[test]
fn a_sample_of_one_groups_epoch_on_anothers_service_is_ignored() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    i.newest_published = Some(0);
    let mut ignored = Ignored::default();
    // Epoch 1 is left's; on right's service (with right's robot count) it is no answer.
    let h = header(1, 0, 4);
    assert!(!i.admit(1, &h, 4, 7, NOW, &mut ignored));
    assert_eq!(ignored.epoch, 1);
    assert_eq!(i.groups[1].last_tick, None);
    assert_eq!(i.groups[0].last_tick, None, "nor counted for left");
    // Nor with left's robot count: not a refusal that would name left's controller.
    assert!(!i.admit(1, &header(1, 0, 6), 6, 7, NOW, &mut ignored));
    assert_eq!((ignored.epoch, ignored.robot_count), (2, 0));
    assert_eq!(i.refused.1, fleet_protocol::wire::Refusal::None);
    // Each on its own service is.
    assert!(offer(&mut i, 0, header(1, 0, 6), 7, NOW));
    assert!(offer(&mut i, 1, header(2, 0, 4), 8, NOW));
}

#[test]
fn the_robot_count_is_the_groups() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    i.newest_published = Some(0);
    let mut ignored = Ignored::default();
    // One command per robot of the whole fleet is not one per robot of the group.
    assert!(!i.admit(0, &header(1, 0, 10), 10, 7, NOW, &mut ignored));
    assert_eq!(ignored.robot_count, 1);
    assert_eq!(i.refused, (1, fleet_protocol::wire::Refusal::RobotCount));
    // Right's count on left's service, too.
    assert!(!i.admit(0, &header(1, 0, 4), 4, 7, NOW, &mut ignored));
    assert_eq!(ignored.robot_count, 2);
    assert!(i.admit(0, &header(1, 0, 6), 6, 7, NOW, &mut ignored));
}

#[test]
fn each_group_has_its_own_last_tick_and_the_wait_is_for_the_missing_ones() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    i.newest_published = Some(3);
    assert_eq!(i.missing(3).to_wire(), 0b11);
    assert!(offer(&mut i, 1, header(2, 3, 4), 8, due(3)));
    assert_eq!(i.missing(3).to_wire(), 0b01, "left still missing");
    assert_eq!(i.describe(i.missing(3)), "`left` (epoch 1)");
    assert_eq!(
        (i.groups[0].last_tick, i.groups[1].last_tick),
        (None, Some(3))
    );
    // A repeat of right's answer is stale; left's is still due.
    assert!(!offer(&mut i, 1, header(2, 3, 4), 8, due(3)));
    assert!(offer(&mut i, 0, header(1, 3, 6), 7, due(3)));
    assert_eq!(i.missing(3).to_wire(), 0);
    // Another publisher claiming left's epoch is an impostor.
    i.newest_published = Some(4);
    assert!(!offer(&mut i, 0, header(1, 4, 6), 9, due(4)));
}

#[test]
fn detach_stops_the_wait_and_activation_attaches_again() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    i.newest_published = Some(5);
    // A Detach of an epoch that is not right's is stale.
    assert_eq!(
        i.control(&request(ControlKind::Detach, 1, 1, 1)),
        Controlled::Nothing
    );
    assert_eq!(
        i.control(&request(ControlKind::Detach, 1, 2, 2)),
        Controlled::Detached(1)
    );
    assert_eq!(i.detached().to_wire(), 0b10);
    assert_eq!(i.missing(5).to_wire(), 0b01, "not waiting for right");
    assert_eq!(i.awaited(5).to_wire(), 0b01);
    // With left detached too, nobody paces the run: the wait is for both again.
    assert_eq!(
        i.control(&request(ControlKind::Detach, 0, 0, 10)),
        Controlled::Detached(0)
    );
    assert_eq!((i.missing(5).to_wire(), i.awaited(5).to_wire()), (0, 0b11));
    i.control(&request(ControlKind::Activate, 0, 1, 11));
    assert_eq!(
        i.detached().to_wire(),
        0b10,
        "left attached again under its own epoch"
    );
    assert!(i.groups[0].pending.is_none());
    // What still comes from the epoch that went down is not applied.
    assert!(!offer(&mut i, 1, header(2, 5, 4), 8, due(5)));
    // Its restart under epoch 3 is activated: attached, waited for, and takes over.
    assert_eq!(
        i.control(&request(ControlKind::Activate, 1, 3, 12)),
        Controlled::Activated(1)
    );
    assert_eq!(i.detached().to_wire(), 0);
    assert_eq!(i.missing(5).to_wire(), 0b11);
    assert!(offer(&mut i, 1, header(3, 5, 4), 9, due(5)));
    assert_eq!(i.groups[1].active_epoch, 3);
    assert_eq!(i.groups[1].epochs, vec![2, 3]);
    assert_eq!(i.groups[0].epochs, vec![1], "left untouched");
    assert_eq!(i.swaps.len(), 1);
    assert_eq!(i.swaps[0].group, "right");
    i.applied(1, 5, CommandJump::default());
    assert_eq!(i.swaps[0].missed_ticks, 0);
}

#[test]
fn a_request_for_an_unknown_group_or_a_repeat_changes_nothing() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    assert_eq!(
        i.control(&request(ControlKind::Activate, 2, 9, 1)),
        Controlled::Nothing
    );
    assert_eq!(
        i.control(&request(ControlKind::Activate, u32::MAX, 9, 2)),
        Controlled::Nothing
    );
    assert_eq!(
        i.control(&request(ControlKind::Activate, 0, 9, 3)),
        Controlled::Activated(0)
    );
    assert_eq!(
        i.control(&request(ControlKind::Detach, 0, 0, 3)),
        Controlled::Nothing,
        "the same request id again"
    );
    let mut odd = request(ControlKind::Activate, 0, 4, 4);
    odd.kind = 99;
    assert_eq!(i.control(&odd), Controlled::Nothing);
    assert_eq!(i.groups[0].pending.map(|p| p.epoch), Some(9));
    assert!(i.groups[1].pending.is_none());
}

#[test]
fn a_standby_takes_over_only_its_own_group() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    i.newest_published = Some(2);
    i.control(&request(ControlKind::Activate, 0, 3, 1));
    // The standby of left (epoch 3) on right's service: not right's epoch, not right's standby.
    assert!(!offer(&mut i, 1, header(3, 2, 4), 9, due(2)));
    assert_eq!(i.groups[1].active_epoch, 2);
    // Outside a lockstep wait, its answer only marks it ready.
    assert!(!offer(&mut i, 0, header(3, 2, 6), 9, NOW));
    assert_eq!(
        i.groups[0].swap_due(2).map(|(p, ready)| (p.epoch, ready)),
        Some((3, true))
    );
    assert_eq!(i.groups[0].active_epoch, 1);
}

#[test]
fn detach_drops_the_pending_swap_so_a_dead_standby_never_takes_over() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    i.newest_published = Some(4);
    // right's swap to epoch 3 is under way; its standby publishes once, then right's
    // controller in charge (epoch 2) fails and the manager detaches right (the standby is
    // killed with it).
    i.control(&request(ControlKind::Activate, 1, 3, 1));
    assert!(!offer(&mut i, 1, header(3, 4, 4), 9, NOW));
    assert!(i.groups[1].swap_due(4).is_some());
    assert_eq!(
        i.control(&request(ControlKind::Detach, 1, 2, 2)),
        Controlled::Detached(1)
    );
    assert_eq!(i.groups[1].swap_due(4), None, "nothing left to switch to");
    // Even a lockstep wait's takeover of what the dead standby had sent switches nothing.
    assert!(!offer(&mut i, 1, header(3, 4, 4), 9, due(4)));
    assert_eq!(i.groups[1].active_epoch, 2);
    assert_eq!(i.groups[1].epochs, vec![2]);
    assert!(i.swaps.is_empty());
}

#[test]
fn a_detach_of_the_pending_epoch_or_of_any_detaches() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    // right's restart (epoch 3) is activated but dies before it takes over: the sim never
    // switched to it, yet its Detach is not stale.
    i.control(&request(ControlKind::Activate, 1, 3, 1));
    assert_eq!(
        i.control(&request(ControlKind::Detach, 1, 3, 2)),
        Controlled::Detached(1)
    );
    assert_eq!((i.detached().to_wire(), i.groups[1].pending), (0b10, None));
    // Its next restart (4): a Detach of "any" epoch detaches too.
    i.control(&request(ControlKind::Activate, 1, 4, 3));
    assert_eq!(i.detached().to_wire(), 0);
    assert_eq!(
        i.control(&request(ControlKind::Detach, 1, 0, 4)),
        Controlled::Detached(1)
    );
    assert_eq!((i.detached().to_wire(), i.groups[1].pending), (0b10, None));
    // An epoch that is neither in charge nor pending is stale.
    i.control(&request(ControlKind::Activate, 1, 5, 5));
    assert_eq!(
        i.control(&request(ControlKind::Detach, 1, 4, 6)),
        Controlled::Nothing
    );
    assert_eq!(i.groups[1].pending.map(|p| p.epoch), Some(5));
}

#[test]
fn a_detached_group_misses_no_deadline() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    let mut c = Counters::new(2);
    i.newest_published = Some(4);
    assert!(offer(&mut i, 0, header(1, 4, 6), 7, NOW));
    // right (its controller down, a restart's backoff) is detached: held stopped by the
    // watchdog, it owes no answer.
    i.control(&request(ControlKind::Detach, 1, 0, 1));
    assert_eq!(c.deadline_missed(&i, 4).to_wire(), 0);
    // left's answer to 5 is late; right still owes none.
    assert_eq!(c.deadline_missed(&i, 5).to_wire(), 0b01);
    // Attached again (its restart activated), right misses like any group.
    i.control(&request(ControlKind::Activate, 1, 3, 2));
    assert_eq!(c.deadline_missed(&i, 6).to_wire(), 0b11);
    assert_eq!(
        (
            c.deadline_misses,
            c.groups[0].deadline_misses,
            c.groups[1].deadline_misses
        ),
        (3, 2, 1)
    );
}

/// Request ids are compared per group: group 0's request resent after group 1's newer one
/// (the first copy lost, say, to a full buffer) is still taken.
#[test]
fn a_groups_request_resent_after_another_groups_newer_one_is_taken() {
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    assert_eq!(
        i.control(&request(ControlKind::Activate, 1, 4, 6)),
        Controlled::Activated(1)
    );
    assert_eq!(
        i.control(&request(ControlKind::Activate, 0, 3, 5)),
        Controlled::Activated(0)
    );
    assert_eq!(
        i.control(&request(ControlKind::Activate, 0, 3, 5)),
        Controlled::Nothing,
        "a repeat of group 0's own request"
    );
    assert_eq!(i.groups[0].pending.map(|p| p.epoch), Some(3));
    assert_eq!(i.groups[1].pending.map(|p| p.epoch), Some(4));
}

#[test]
fn the_owner_answering_a_tick_it_answered_while_a_newer_state_is_out_is_refused_at_once() {
    use fleet_protocol::wire::Refusal;
    let s = two_groups();
    let mut i: Intake<'_, u32> = Intake::new(&s, 1);
    let mut ignored = Ignored::default();
    for tick in 0..=5 {
        i.newest_published = Some(tick);
        assert!(offer(&mut i, 0, header(1, tick, 6), 7, due(tick)));
    }
    // A repeat while no newer state is out is only ignored (a republished state's answer).
    assert!(!i.admit(0, &header(1, 5, 6), 6, 7, due(5), &mut ignored));
    assert_eq!((ignored.tick, i.refused.1), (1, Refusal::None));
    // An impostor's old answers are not the owner's: no refusal of the owner's epoch.
    i.newest_published = Some(6);
    assert!(!i.admit(0, &header(1, 1, 6), 6, 9, due(6), &mut ignored));
    assert_eq!(i.refused.1, Refusal::None);
    // A late answer, new to the sim, is late, not stale.
    i.newest_published = Some(8);
    assert!(!i.admit(0, &header(1, 6, 6), 6, 7, due(8), &mut ignored));
    assert_eq!(i.refused.1, Refusal::None);
    // The owner answering tick 3 (5 behind the state out, and answered already): stale.
    assert!(!i.admit(0, &header(1, 3, 6), 6, 7, due(8), &mut ignored));
    assert_eq!(i.refused, (1, Refusal::StaleTick));
    assert_eq!(ignored.tick, 3, "counted with the other answers not due");
    // Right's controller is untouched by it.
    assert!(offer(&mut i, 1, header(2, 8, 4), 8, due(8)));
}
