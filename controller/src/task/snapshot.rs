//! The built-in controller's own handover state: per robot what is not a function of the
//! state sample, frozen by the old controller and thawed by the new one at a live swap. On the
//! wire it is opaque bytes (state format [`FORMAT`], version [`VERSION`]): 32 bytes per robot
//! of the controller's group, in the group's order, little-endian, in the field order below.

/// The state format's name in the handover header.
pub const FORMAT: &str = "fleet-builtin";
/// Its version: bump it when the bytes change.
pub const VERSION: u32 = 1;
/// Bytes per robot.
pub const LEN: usize = 32;

/// One robot's frozen task state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TaskSnapshot {
    /// A [`fleet_protocol::wire::TaskPhase`] word.
    pub phase: u32,
    /// 1 when the parked latch is set.
    pub parked: u32,
    /// The flatness tracker's integrated V (m/s).
    pub tracker_v: f64,
    /// Progress along the path (pure pursuit's index of the closest point).
    pub progress: f64,
    /// 1 once the tracking part of the task has handed over to parking.
    pub tracking_finished: u32,
}

impl TaskSnapshot {
    /// Appends the snapshot's [`LEN`] bytes.
    pub fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.phase.to_le_bytes());
        out.extend_from_slice(&self.parked.to_le_bytes());
        out.extend_from_slice(&self.tracker_v.to_le_bytes());
        out.extend_from_slice(&self.progress.to_le_bytes());
        out.extend_from_slice(&self.tracking_finished.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
    }

    /// Reads a snapshot from exactly [`LEN`] bytes.
    pub fn read(b: &[u8]) -> Option<Self> {
        if b.len() != LEN {
            return None;
        }
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
        let f64_at = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        Some(Self {
            phase: u32_at(0),
            parked: u32_at(4),
            tracker_v: f64_at(8),
            progress: f64_at(16),
            tracking_finished: u32_at(24),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_snapshot_round_trips_through_its_bytes() {
        let s = TaskSnapshot {
            phase: 1,
            parked: 1,
            tracker_v: 0.123456789,
            progress: 42.5,
            tracking_finished: 1,
        };
        let mut bytes = Vec::new();
        s.write(&mut bytes);
        assert_eq!(bytes.len(), LEN);
        assert_eq!(TaskSnapshot::read(&bytes), Some(s));
        assert_eq!(TaskSnapshot::read(&bytes[1..]), None);
    }
}
