//! A section's keys as serde sees them, so that the documentation test and the error messages
//! name the keys a file may hold without anyone spelling them a second time.

use serde::de::{self, Deserialize, Deserializer, Visitor};

/// The keys of a serde struct as written in a file (after `rename_all`), in field order.
///
/// Serde's derive hands its field names to `deserialize_struct`; a deserializer that only
/// records them and then refuses is enough to read them, with no macro of our own.
pub fn field_names<T: for<'de> Deserialize<'de>>() -> &'static [&'static str] {
    let mut names = None;
    let _ = T::deserialize(Grab(&mut names));
    names.unwrap_or(&[])
}

struct Grab<'a>(&'a mut Option<&'static [&'static str]>);

#[derive(Debug)]
struct Stop;

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("field names read")
    }
}

impl std::error::Error for Stop {}

impl de::Error for Stop {
    fn custom<M: std::fmt::Display>(_: M) -> Self {
        Stop
    }
}

impl<'de> Deserializer<'de> for Grab<'_> {
    type Error = Stop;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Stop> {
        *self.0 = Some(fields);
        Err(Stop)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields, rename_all = "kebab-case")]
    #[allow(dead_code)]
    struct Two {
        physics_hz: u32,
        mode: String,
    }

    #[test]
    fn names_are_the_renamed_fields_in_order() {
        assert_eq!(field_names::<Two>(), ["physics-hz", "mode"]);
        assert!(field_names::<u32>().is_empty(), "not a struct: no keys");
    }
}
