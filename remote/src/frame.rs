//! The frame of a relayed sample: a 16-byte prefix, the header's exact bytes, the slice's bytes.
//!
//! ```text
//!  0  u32 magic = FRAME_MAGIC ("1FLZ" little-endian: fleet-zenoh frame v1)
//!  4  u32 kind  = 1 state | 2 commands
//!  8  u64 seq   = per key, from 0, +1 per put
//! 16  header bytes (StateHeader 104 B | CommandHeader 40 B), then count × 136 | 56 B
//! ```
//! Every field is little-endian, as iceoryx2 holds them on the hosts we run on; a big-endian
//! peer reads the magic wrong and is refused. The header's own schema version and layout
//! fingerprint are checked by whoever consumes it, as the local processes do.

use fleet_protocol::wire::{CommandHeader, RobotCommand, RobotState, StateHeader};
use thiserror::Error;

/// `"1FLZ"` read as a little-endian u32.
pub const FRAME_MAGIC: u32 = 0x5A4C_4631;
/// Bytes before the header.
pub const PREFIX_LEN: usize = 16;

/// What a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum FrameKind {
    State = 1,
    Commands = 2,
}

/// Why bytes are not a frame of the expected kind.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FrameError {
    #[error("a frame of {0} bytes is shorter than its {PREFIX_LEN}-byte prefix")]
    TooShort(usize),
    #[error("the frame's magic is {0:#010x}, not {FRAME_MAGIC:#010x}: not a fleet frame (or a big-endian peer)")]
    Magic(u32),
    #[error("the frame carries kind {found}, expected {expected}")]
    Kind { found: u32, expected: u32 },
    #[error("the frame's {len} bytes are not a {header}-byte header and whole {item}-byte items")]
    Length {
        len: usize,
        header: usize,
        item: usize,
    },
    #[error("the frame's header says {said} items, its payload holds {held}")]
    Count { said: usize, held: usize },
}

/// A `#[repr(C)]` wire type with no padding whose every bit pattern is a valid value (integers
/// and floats only), so its bytes can be copied out and back.
///
/// # Safety
/// Implement only for such types; the size checks below pin that there is no padding.
pub unsafe trait Plain: Copy + Default + 'static {}

// SAFETY: integer and float fields only, no padding (the sizes are pinned below).
unsafe impl Plain for StateHeader {}
unsafe impl Plain for CommandHeader {}
unsafe impl Plain for RobotState {}
unsafe impl Plain for RobotCommand {}

const _: () = {
    assert!(std::mem::size_of::<StateHeader>() == 104);
    assert!(std::mem::size_of::<CommandHeader>() == 40);
    assert!(std::mem::size_of::<RobotState>() == 136);
    assert!(std::mem::size_of::<RobotCommand>() == 56);
};

fn bytes_of<T: Plain>(values: &[T]) -> &[u8] {
    // SAFETY: T is Plain (no padding), so every byte of the slice is initialised.
    unsafe { std::slice::from_raw_parts(values.as_ptr().cast(), std::mem::size_of_val(values)) }
}

/// Reads the `i`-th `T` of `bytes` (which holds at least `(i+1) × size_of::<T>()` bytes).
fn read_at<T: Plain>(bytes: &[u8], i: usize) -> T {
    let size = std::mem::size_of::<T>();
    let chunk = &bytes[i * size..(i + 1) * size];
    // SAFETY: the chunk holds exactly one T's bytes and any bit pattern is a valid T (Plain).
    unsafe { std::ptr::read_unaligned(chunk.as_ptr().cast()) }
}

/// A header type of the wire with its item type and frame kind.
pub trait FrameHeader: Plain {
    type Item: Plain;
    const KIND: FrameKind;
    /// The number of items the header says the slice holds.
    fn count(&self) -> usize;
}

impl FrameHeader for StateHeader {
    type Item = RobotState;
    const KIND: FrameKind = FrameKind::State;
    fn count(&self) -> usize {
        self.robot_count as usize
    }
}

impl FrameHeader for CommandHeader {
    type Item = RobotCommand;
    const KIND: FrameKind = FrameKind::Commands;
    fn count(&self) -> usize {
        self.robot_count as usize
    }
}

/// The frame of one sample: `seq`, the header, the items (one bulk copy each).
pub fn encode<H: FrameHeader>(seq: u64, header: &H, items: &[H::Item]) -> Vec<u8> {
    let mut out =
        Vec::with_capacity(PREFIX_LEN + std::mem::size_of::<H>() + std::mem::size_of_val(items));
    out.extend_from_slice(&FRAME_MAGIC.to_le_bytes());
    out.extend_from_slice(&(H::KIND as u32).to_le_bytes());
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(bytes_of(std::slice::from_ref(header)));
    out.extend_from_slice(bytes_of(items));
    out
}

/// A decoded frame: its sequence number and header; the items stay in the frame's bytes
/// until [`Decoded::item`] or [`Decoded::copy_items`] reads them.
#[derive(Debug)]
pub struct Decoded<'a, H: FrameHeader> {
    pub seq: u64,
    pub header: H,
    items: &'a [u8],
}

impl<H: FrameHeader> Decoded<'_, H> {
    /// The number of items (the header's count, checked against the bytes).
    pub fn len(&self) -> usize {
        self.items.len() / std::mem::size_of::<H::Item>()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `i`-th item (`i < len()`).
    pub fn item(&self, i: usize) -> H::Item {
        read_at(self.items, i)
    }

    /// All items, copied out.
    pub fn copy_items(&self) -> Vec<H::Item> {
        (0..self.len()).map(|i| self.item(i)).collect()
    }
}

/// Checks the prefix (magic, kind), the length and the header's count, and reads the header.
pub fn decode<H: FrameHeader>(bytes: &[u8]) -> Result<Decoded<'_, H>, FrameError> {
    if bytes.len() < PREFIX_LEN {
        return Err(FrameError::TooShort(bytes.len()));
    }
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    let magic = word(0);
    if magic != FRAME_MAGIC {
        return Err(FrameError::Magic(magic));
    }
    let kind = word(4);
    if kind != H::KIND as u32 {
        return Err(FrameError::Kind {
            found: kind,
            expected: H::KIND as u32,
        });
    }
    let seq = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let (header_len, item_len) = (std::mem::size_of::<H>(), std::mem::size_of::<H::Item>());
    let body = &bytes[PREFIX_LEN..];
    if body.len() < header_len || !(body.len() - header_len).is_multiple_of(item_len) {
        return Err(FrameError::Length {
            len: bytes.len(),
            header: header_len,
            item: item_len,
        });
    }
    let header: H = read_at(&body[..header_len], 0);
    let items = &body[header_len..];
    let held = items.len() / item_len;
    if header.count() != held {
        return Err(FrameError::Count {
            said: header.count(),
            held,
        });
    }
    Ok(Decoded { seq, header, items })
}

/// The receiving end's check of one key's sequence numbers: each frame must be the one after
/// the last. The first frame may have any number (a join may subscribe mid-run); a repeat of
/// the last or an older one is a duplicate (the bridge re-sends the newest state to a join that
/// just got its epoch); a gap is counted out of order (over reliable TCP it stays 0).
#[derive(Debug, Default, Clone)]
pub struct SeqCheck {
    last: Option<u64>,
    pub out_of_order: u64,
}

/// What [`SeqCheck::accept`] says of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqVerdict {
    /// The next one (or the first): use it.
    Next,
    /// Seen already: skip it.
    Duplicate,
    /// Frames are missing before it: counted, and used (it is the newest).
    Gap,
}

impl SeqCheck {
    pub fn accept(&mut self, seq: u64) -> SeqVerdict {
        match self.last {
            Some(last) if seq <= last => SeqVerdict::Duplicate,
            Some(last) if seq != last + 1 => {
                self.out_of_order += 1;
                self.last = Some(seq);
                SeqVerdict::Gap
            }
            _ => {
                self.last = Some(seq);
                SeqVerdict::Next
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(i: usize) -> RobotState {
        RobotState {
            x: i as f64 + 0.5,
            y: -(i as f64),
            theta: 0.1,
            status: 3,
            task_done: 1,
            ref_x: 1.0 + i as f64,
            ref_y: 2.0,
            ref_theta: -0.5,
            ref_v: 0.4,
            ref_omega: 0.1,
            ref_accel: -0.25,
            path_progress: 3.0 * i as f64,
            path_x: 6.5,
            path_y: 7.5,
            ..Default::default()
        }
    }

    #[test]
    fn a_state_frame_round_trips_bit_for_bit() {
        let states: Vec<RobotState> = (0..5).map(state).collect();
        let header = StateHeader::new(1, 42, 2.1, 5, &[3, 7]);
        let bytes = encode(9, &header, &states);
        assert_eq!(bytes.len(), 16 + 104 + 5 * 136);
        assert_eq!(&bytes[0..4], b"1FLZ");
        let d = decode::<StateHeader>(&bytes).unwrap();
        assert_eq!(d.seq, 9);
        assert_eq!(d.header, header);
        assert_eq!(d.header.active_epoch(1), 7);
        assert_eq!(d.copy_items(), states);
        // Odd offsets too: the items are read unaligned.
        let mut shifted = vec![0u8];
        shifted.extend_from_slice(&bytes);
        assert_eq!(
            decode::<StateHeader>(&shifted[1..]).unwrap().item(4),
            states[4]
        );
    }

    #[test]
    fn a_command_frame_round_trips_and_is_not_a_state() {
        let commands = vec![RobotCommand::parking(0.5, -0.25, true); 3];
        let mut header = CommandHeader::new(4, 17, 3, 123);
        header.compute_ns = 99;
        let bytes = encode(0, &header, &commands);
        let d = decode::<CommandHeader>(&bytes).unwrap();
        assert_eq!((d.seq, d.header, d.len()), (0, header, 3));
        assert_eq!(d.item(2).v, 0.5);
        assert_eq!(
            decode::<StateHeader>(&bytes).unwrap_err(),
            FrameError::Kind {
                found: 2,
                expected: 1
            }
        );
    }

    #[test]
    fn bad_frames_are_refused_naming_why() {
        let header = CommandHeader::new(4, 17, 2, 0);
        let good = encode(0, &header, &[RobotCommand::default(); 2]);
        assert_eq!(
            decode::<CommandHeader>(&good[..8]).unwrap_err(),
            FrameError::TooShort(8)
        );
        let mut bad = good.clone();
        bad[0..4].copy_from_slice(&FRAME_MAGIC.to_be_bytes());
        assert!(matches!(
            decode::<CommandHeader>(&bad),
            Err(FrameError::Magic(_))
        ));
        assert!(matches!(
            decode::<CommandHeader>(&good[..good.len() - 1]),
            Err(FrameError::Length { .. })
        ));
        assert!(matches!(
            decode::<CommandHeader>(&good[..16 + 39]),
            Err(FrameError::Length { .. })
        ));
        // The header says 2 commands, the payload holds 1.
        assert_eq!(
            decode::<CommandHeader>(&good[..good.len() - 56]).unwrap_err(),
            FrameError::Count { said: 2, held: 1 }
        );
        assert!(FrameError::Magic(1).to_string().contains("big-endian"));
    }

    #[test]
    fn sequence_numbers_are_checked_one_after_the_other() {
        let mut check = SeqCheck::default();
        assert_eq!(check.accept(5), SeqVerdict::Next, "the first may be any");
        assert_eq!(check.accept(6), SeqVerdict::Next);
        assert_eq!(check.accept(6), SeqVerdict::Duplicate);
        assert_eq!(check.accept(2), SeqVerdict::Duplicate);
        assert_eq!(check.out_of_order, 0);
        assert_eq!(check.accept(9), SeqVerdict::Gap);
        assert_eq!(check.out_of_order, 1);
        assert_eq!(check.accept(10), SeqVerdict::Next);
    }
}
