//! A set of controller groups by index, as the wire carries it: bit g for group g of the
//! fleet description's `groups` (the `RunStatus` words `watchdog_groups`, `waiting_groups`,
//! `detached_groups`). The words stay `u32` in the `#[repr(C)]` payloads (the layout other
//! languages read); everything else holds a [`GroupSet`], converted at the wire by
//! [`GroupSet::from_wire`] and [`GroupSet::to_wire`], so that no `1 << g` is written anywhere
//! else.

use std::ops::{BitOr, BitOrAssign};

use crate::wire::MAX_GROUPS;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct GroupSet(u32);

impl GroupSet {
    /// No group.
    pub const EMPTY: Self = Self(0);

    /// The set of group `g` alone.
    ///
    /// # Panics
    /// If `g` is not below [`MAX_GROUPS`] (the scenario refuses more groups).
    pub fn one(g: usize) -> Self {
        assert!(g < MAX_GROUPS, "group {g}: at most {MAX_GROUPS} groups");
        Self(1 << g)
    }

    /// A set as a wire word holds it.
    pub const fn from_wire(bits: u32) -> Self {
        Self(bits)
    }

    /// The wire word.
    pub const fn to_wire(self) -> u32 {
        self.0
    }

    /// Whether group `g` is in the set (never, for an index past the word).
    pub fn contains(self, g: usize) -> bool {
        g < u32::BITS as usize && self.0 & (1 << g) != 0
    }

    pub fn insert(&mut self, g: usize) {
        *self |= Self::one(g);
    }

    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The groups in the set, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..u32::BITS as usize).filter(move |&g| self.contains(g))
    }
}

impl BitOr for GroupSet {
    type Output = Self;
    fn bitor(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
}

impl BitOrAssign for GroupSet {
    fn bitor_assign(&mut self, other: Self) {
        self.0 |= other.0;
    }
}

impl FromIterator<usize> for GroupSet {
    fn from_iter<I: IntoIterator<Item = usize>>(groups: I) -> Self {
        let mut set = Self::EMPTY;
        for g in groups {
            set.insert(g);
        }
        set
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bit g is group g, both ways, and the set iterates what it holds.
    #[test]
    fn bit_g_is_group_g_on_the_wire_and_back() {
        let set: GroupSet = [0, 2, 15].into_iter().collect();
        assert_eq!(set.to_wire(), 0b1000_0000_0000_0101);
        assert_eq!(GroupSet::from_wire(set.to_wire()), set);
        assert_eq!(set.iter().collect::<Vec<_>>(), [0, 2, 15]);
        assert!(set.contains(2) && !set.contains(1) && !set.contains(40));
        assert!(GroupSet::EMPTY.is_empty() && !set.is_empty());
        assert_eq!(
            GroupSet::one(1) | GroupSet::one(3),
            GroupSet::from_wire(0b1010)
        );
    }

    #[test]
    #[should_panic(expected = "at most")]
    fn a_group_past_the_limit_is_a_bug() {
        GroupSet::one(MAX_GROUPS);
    }
}
