//! Builds the errors that name a key, and the checks every section shares (finite numbers,
//! positive ones, angles, poses).

use super::limits::{MAX_ANGLE_RAD, MAX_MAGNITUDE};
use super::ScenarioError;

/// Builds [`ScenarioError::Invalid`] for one key.
pub(crate) struct Checker<'a> {
    pub origin: &'a str,
}

impl Checker<'_> {
    pub fn fail(&self, key: impl Into<String>, message: impl Into<String>) -> ScenarioError {
        ScenarioError::Invalid {
            path: self.origin.to_owned(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// Finite, and within [`MAX_MAGNITUDE`]: every such number may reach the physics
    /// engine's `f32`s, where a larger one is infinite.
    pub fn finite(&self, key: &str, values: &[f64]) -> Result<(), ScenarioError> {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(self.fail(key, format!("must be a finite number, got {v}")));
        }
        match values.iter().find(|v| v.abs() > MAX_MAGNITUDE) {
            Some(v) => Err(self.fail(
                key,
                format!(
                    "must be within ±{MAX_MAGNITUDE:e} (the physics engine's 32-bit floats), \
                     got {v:e}"
                ),
            )),
            None => Ok(()),
        }
    }

    /// An angle (rad): finite and within ±[`MAX_ANGLE_RAD`].
    pub fn angle(&self, key: &str, value: f64) -> Result<(), ScenarioError> {
        if !value.is_finite() {
            return Err(self.fail(key, format!("must be a finite number, got {value}")));
        }
        if value.abs() > MAX_ANGLE_RAD {
            return Err(self.fail(
                key,
                format!("must be an angle within ±{MAX_ANGLE_RAD} rad, got {value:e}"),
            ));
        }
        Ok(())
    }

    /// A pose `[x, y, heading]`: finite, its heading an [`angle`](Self::angle).
    pub fn pose(&self, key: &str, pose: &[f64; 3]) -> Result<(), ScenarioError> {
        self.finite(key, &pose[..2])?;
        self.angle(&format!("{key}[2]"), pose[2])
    }

    pub fn positive(&self, key: &str, values: &[f64]) -> Result<(), ScenarioError> {
        self.finite(key, values)?;
        match values.iter().find(|v| **v <= 0.0) {
            Some(v) => Err(self.fail(key, format!("must be greater than zero, got {v}"))),
            None => Ok(()),
        }
    }
}
