//! The event collector: rapier's robot–robot contact starts and stops, and the touch test
//! that counts a start as a collision.

use std::sync::{Mutex, PoisonError};

use rapier2d::prelude::*;

use super::geometry::touch;
use super::Contacts;

fn robot_of(colliders: &ColliderSet, h: ColliderHandle) -> Option<usize> {
    let tag = colliders.get(h)?.user_data;
    (tag != 0).then(|| (tag - 1) as usize)
}

/// A robot–robot contact that rapier started or stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct PairEvent {
    started: bool,
    colliders: [ColliderHandle; 2],
    robots: [usize; 2],
}

impl PairEvent {
    /// The pair's robots, lower index first.
    fn key(&self) -> (usize, usize) {
        let [a, b] = self.robots;
        (a.min(b), a.max(b))
    }
}

/// Takes the robot–robot contact events of a physics step as rapier reports them (it emits
/// them in a sorted order, serially, so the list does not depend on threads).
#[derive(Default)]
pub(in crate::world) struct EventCollector {
    events: Mutex<Vec<PairEvent>>,
}

impl EventHandler for EventCollector {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        colliders: &ColliderSet,
        event: CollisionEvent,
        _pair: Option<&ContactPair>,
    ) {
        let (started, h1, h2) = match event {
            CollisionEvent::Started(h1, h2, _) => (true, h1, h2),
            CollisionEvent::Stopped(h1, h2, _) => (false, h1, h2),
        };
        if let (Some(a), Some(b)) = (robot_of(colliders, h1), robot_of(colliders, h2)) {
            self.events
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .push(PairEvent {
                    started,
                    colliders: [h1, h2],
                    robots: [a, b],
                });
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

impl Contacts {
    /// Takes the contacts the last physics step started and stopped, and counts those whose
    /// footprints touch now. A robot that touched another has a clearance of 0 from then on,
    /// even if the contact ended before the next sample.
    pub(in crate::world) fn take_events(&mut self, colliders: &ColliderSet) {
        let events = self
            .collector
            .events
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner);
        for e in events.drain(..) {
            if e.started {
                self.near.insert(e.key(), e);
            } else {
                self.near.remove(&e.key());
            }
        }
        let Self {
            near,
            shapes,
            collisions,
            clearance,
            total,
            ..
        } = self;
        near.retain(|_, n| {
            let [h1, h2] = n.colliders;
            let [a, b] = n.robots;
            let (Some(c1), Some(c2)) = (colliders.get(h1), colliders.get(h2)) else {
                return false;
            };
            if !touch(&shapes[a], c1.position(), &shapes[b], c2.position()) {
                return true;
            }
            *total += 1;
            for i in [a, b] {
                collisions[i] += 1;
                clearance[i] = 0.0;
            }
            false
        });
    }
}
