//! The layout of every wire type a controller touches, as data: type name, size, alignment,
//! and each field's name, type and offset. The offsets and sizes come from the compiler
//! (`offset_of!`, `size_of`), so this table cannot disagree with the code; `docs/PROTOCOL.md`
//! prints the same table, and a test keeps the two equal.
//!
//! iceoryx2 checks only a payload's type name, size and alignment. Two builds whose fields are
//! ordered differently but have the same size would silently misread each other, so the state
//! and command headers also carry [`LAYOUT_FINGERPRINT`]: a 64-bit FNV-1a hash of
//! [`canonical_text`], which every reader compares with its own.

use core::mem::{align_of, offset_of, size_of};

use crate::wire::{
    CommandHeader, DescriptionHeader, HandoverHeader, RobotCommand, RobotState, StateHeader,
};

/// One field of a wire type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    /// `f64`, `u32`, `u64`, or `u8[N]` / `u32[N]` for an array.
    pub ty: &'static str,
    pub offset: usize,
}

/// One wire type: its iceoryx2 type name, size, alignment and fields in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeLayout {
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    pub fields: &'static [Field],
}

macro_rules! layout {
    ($t:ty, $name:literal, { $($field:ident : $ty:literal),* $(,)? }) => {
        TypeLayout {
            type_name: $name,
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: &[$(Field { name: stringify!($field), ty: $ty, offset: offset_of!($t, $field) }),*],
        }
    };
}

/// The wire types a controller reads or writes, in the order the fingerprint takes them.
pub const LAYOUTS: &[TypeLayout] = &[
    layout!(RobotState, "fleet::RobotState", {
        x: "f64", y: "f64", theta: "f64", v: "f64", omega: "f64",
        wheel_left: "f64", wheel_right: "f64", status: "u32", task_done: "u32",
        ref_x: "f64", ref_y: "f64", ref_theta: "f64", ref_v: "f64", ref_omega: "f64",
        ref_accel: "f64", path_progress: "f64", path_x: "f64", path_y: "f64",
    }),
    layout!(RobotCommand, "fleet::RobotCommand", {
        v: "f64", omega: "f64", ref_x: "f64", ref_y: "f64", tracking_error: "f64",
        reference_duration: "f64", task_status: "u32", phase: "u32",
    }),
    layout!(StateHeader, "fleet::StateHeader", {
        schema_version: "u32", flags: "u32", layout_fingerprint: "u64", tick: "u64",
        sim_time: "f64", robot_count: "u32", group_count: "u32", active_epochs: "u32[16]",
    }),
    layout!(CommandHeader, "fleet::CommandHeader", {
        schema_version: "u32", epoch: "u32", layout_fingerprint: "u64", tick: "u64",
        robot_count: "u32", compute_ns: "u32", sent_at_ns: "u64",
    }),
    layout!(DescriptionHeader, "fleet::DescriptionHeader", {
        schema_version: "u32", robot_count: "u32", layout_fingerprint: "u64", text_len: "u64",
    }),
    layout!(HandoverHeader, "fleet::HandoverHeader", {
        schema_version: "u32", from_epoch: "u32", layout_fingerprint: "u64", tick: "u64",
        robot_count: "u32", state_version: "u32", state_len: "u64", state_format: "u8[64]",
    }),
];

/// The text the fingerprint hashes: per type a line `TYPE_NAME SIZE ALIGN`, then per field a
/// line `  NAME TYPE OFFSET`, each ending in `\n`.
pub fn canonical_text() -> String {
    let mut text = String::new();
    for t in LAYOUTS {
        text.push_str(&format!("{} {} {}\n", t.type_name, t.size, t.align));
        for f in t.fields {
            text.push_str(&format!("  {} {} {}\n", f.name, f.ty, f.offset));
        }
    }
    text
}

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
pub const fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < bytes.len() {
        hash ^= bytes[i] as u64;
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    hash
}

/// The fingerprint of [`LAYOUTS`]: `fnv1a64(canonical_text())`. Pinned here (computing it in
/// a `const` would need const formatting) and recomputed by a test, so that a layout change
/// without a new fingerprint fails the tests.
pub const LAYOUT_FINGERPRINT: u64 = 0x610c_2582_0897_89bc;

/// The size in bytes of a hand-written field type ([`Field::ty`]: `u8`, `u32`, `u64`, `f64`,
/// or `T[n]` of those), `None` for any other text. For the tests that check the tables (here
/// and against docs/PROTOCOL.md).
#[doc(hidden)]
pub fn size_of_ty(ty: &str) -> Option<usize> {
    match ty {
        "f64" | "u64" => Some(8),
        "u32" => Some(4),
        "u8" => Some(1),
        _ => {
            let (element, n) = ty.strip_suffix(']')?.split_once('[')?;
            n.parse::<usize>().ok()?.checked_mul(size_of_ty(element)?)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_type_sizes() {
        assert_eq!(size_of_ty("u32"), Some(4));
        assert_eq!(size_of_ty("f64[3]"), Some(24));
        assert_eq!(size_of_ty("u8[64]"), Some(64));
        assert_eq!(size_of_ty("u16"), None);
        assert_eq!(size_of_ty("u8[x]"), None);
    }

    /// The hand-written field types agree with the compiler's layout: fields in order, no gap,
    /// no overlap, and the last one ends at the type's size.
    #[test]
    fn field_types_tile_each_type_exactly() {
        for t in LAYOUTS {
            let mut end = 0;
            for f in t.fields {
                assert_eq!(
                    f.offset, end,
                    "{}.{}: a gap or an overlap",
                    t.type_name, f.name
                );
                end = f.offset
                    + size_of_ty(f.ty).unwrap_or_else(|| {
                        panic!("{}.{}: unknown field type", t.type_name, f.name)
                    });
            }
            assert_eq!(end, t.size, "{}: fields do not fill it", t.type_name);
        }
    }

    #[test]
    fn type_names_are_the_ones_iceoryx2_checks() {
        use iceoryx2::prelude::ZeroCopySend;
        // SAFETY: type_name only returns the `#[type_name]` string.
        let names = unsafe {
            [
                RobotState::type_name(),
                RobotCommand::type_name(),
                StateHeader::type_name(),
                CommandHeader::type_name(),
                DescriptionHeader::type_name(),
                HandoverHeader::type_name(),
            ]
        };
        let table: Vec<_> = LAYOUTS.iter().map(|t| t.type_name).collect();
        assert_eq!(names.to_vec(), table);
    }

    #[test]
    fn the_pinned_fingerprint_is_the_hash_of_the_layouts() {
        let hash = fnv1a64(canonical_text().as_bytes());
        assert_eq!(
            LAYOUT_FINGERPRINT, hash,
            "the wire layouts changed: set LAYOUT_FINGERPRINT to {hash:#018x} (and bump \
             SCHEMA_VERSION if the meaning changed)"
        );
    }

    #[test]
    fn fnv1a64_matches_its_reference_values() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
