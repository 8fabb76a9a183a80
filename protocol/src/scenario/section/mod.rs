//! The scenario's sections, one file each: the serde struct (kebab-case keys, unknown keys
//! refused, defaults), its documentation on its fields, and its range checks beside it. Where
//! the section's resolved form is the section itself (timing, parking, avoidance,
//! supervision, noise, sensors), the same struct is the raw, the resolved and the frozen form,
//! so freezing it is a plain serialization; `configs/README.md` documents every key, which
//! `documented.rs` holds to the structs ([`keys::field_names`]).
//!
//! Adding a key: a field with its doc comment and default here, its check in the section's
//! [`Section::check`], its row in configs/README.md (the test says which is missing).

mod avoidance;
mod controller;
pub mod keys;
mod noise;
mod parking;
mod scenario;
mod sensors;
mod supervision;
mod timing;
mod tracking;
mod world;

#[cfg(test)]
mod documented;
#[cfg(test)]
mod tests;

use std::marker::PhantomData;

pub use avoidance::AvoidanceSection;
pub use controller::ControllerSection;
pub(crate) use controller::Laws;
pub use noise::{stream as noise_stream, NoiseSection};
pub use parking::ParkingSection;
pub use scenario::ScenarioSection;
pub use sensors::{ContactSection, LidarSection, NeighboursSection, SensorsSection};
pub use supervision::SupervisionSection;
pub use timing::TimingSection;
pub use tracking::{PurePursuitSection, TrackingSection};
pub use world::WorldSection;

use super::validate::Checker;
use super::ScenarioError;
use crate::ranges::{self, Zero};

/// One table of a scenario file.
pub(crate) trait Section: for<'de> serde::Deserialize<'de> + serde::Serialize {
    /// Its dotted name as written in a file (`timing`, `controller.parking`).
    const TABLE: &'static str;

    /// Its range checks, each error naming its key (through `k`).
    fn check(&self, k: &Keys<Self>) -> Result<(), ScenarioError>;

    /// Checks it, errors named as in `c`'s file.
    fn checked(&self, c: &Checker) -> Result<(), ScenarioError> {
        self.check(&Keys::new(c))
    }
}

/// A section's keys in its errors (`timing.physics-hz`) and the range checks they share. In
/// the crate's tests, a key that is not one of the section's fields panics: an error can only
/// name a key the file may hold.
pub(crate) struct Keys<'a, S> {
    c: &'a Checker<'a>,
    of: PhantomData<fn(&S)>,
}

impl<'a, S: Section> Keys<'a, S> {
    pub(super) fn new(c: &'a Checker<'a>) -> Self {
        Self { c, of: PhantomData }
    }

    /// `TABLE.name`.
    pub fn key(&self, name: &str) -> String {
        if cfg!(test) {
            let keys = keys::field_names::<S>();
            assert!(
                keys.contains(&name),
                "{name} is not a key of [{}]",
                S::TABLE
            );
        }
        format!("{}.{name}", S::TABLE)
    }

    /// The file's checker, for keys below this section's (`world.obstacles[0].box.size`).
    pub fn checker(&self) -> &Checker<'a> {
        self.c
    }

    pub fn fail(&self, name: &str, message: impl Into<String>) -> ScenarioError {
        self.c.fail(self.key(name), message)
    }

    /// Finite and greater than zero.
    pub fn positive(&self, name: &str, values: &[f64]) -> Result<(), ScenarioError> {
        self.c.positive(&self.key(name), values)
    }

    /// An integer in `[min, max]` ([`ranges::count`]).
    pub fn count(&self, name: &str, value: u64, min: u64, max: u64) -> Result<(), ScenarioError> {
        ranges::count(value, min, max).map_err(|e| self.fail(name, e))?;
        Ok(())
    }

    /// Seconds in `(0, max]` or `[0, max]` ([`ranges::seconds`]).
    pub fn seconds(
        &self,
        name: &str,
        value: f64,
        zero: Zero,
        max: f64,
    ) -> Result<(), ScenarioError> {
        ranges::seconds(value, zero, max).map_err(|e| self.fail(name, e))?;
        Ok(())
    }

    /// Positive and at most `max`.
    pub fn positive_at_most(&self, name: &str, value: f64, max: f64) -> Result<(), ScenarioError> {
        self.positive(name, &[value])?;
        if value > max {
            return Err(self.fail(name, format!("{value} is above the limit of {max}")));
        }
        Ok(())
    }

    /// A number in `[0, max]` (a standard deviation, a spread, a probability).
    pub fn within(&self, name: &str, value: f64, max: f64) -> Result<(), ScenarioError> {
        if value.is_finite() && (0.0..=max).contains(&value) {
            return Ok(());
        }
        Err(self.fail(name, format!("must be in [0, {max}], got {value}")))
    }

    /// The refusal of a key that asks for what this release does not simulate: accepted off
    /// (its default), never silently ignored on.
    pub fn not_simulated(&self, name: &str, what: &str) -> ScenarioError {
        self.fail(
            name,
            format!(
                "{what} is not simulated in this release: leave the key at its default (off) or \
                 drop it"
            ),
        )
    }
}
