//! `[controller]`: the controller program and the built-in controller's laws, each law a
//! section of its own (`[controller.parking]`, `.tracking`, `.pure-pursuit`, `.avoidance`).
//! Its `laws` are the run's settings, or a group's with its `settings` laid over them.

use serde::{Deserialize, Serialize};

use super::{AvoidanceSection, ParkingSection, PurePursuitSection, Section, TrackingSection};
use crate::scenario::validate::Checker;
use crate::scenario::{ScenarioError, TrackingSettings};

#[derive(Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case", default)]
pub struct ControllerSection {
    /// The controller program (`["python3", "park.py"]`, checked by
    /// [`ControllerProgram::from_value`](crate::scenario::ControllerProgram::from_value));
    /// absent or `"builtin"`: the built-in one. Not a `--set` key.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub command: Option<toml::Value>,
    pub parking: ParkingSection,
    pub tracking: TrackingSection,
    pub pure_pursuit: PurePursuitSection,
    pub avoidance: AvoidanceSection,
}

/// The laws' settings, checked and resolved.
pub(crate) type Laws = (ParkingSection, TrackingSettings, AvoidanceSection);

impl ControllerSection {
    /// The laws' settings, each section checked, the two trackers' resolved together.
    pub(crate) fn laws(&self, c: &Checker) -> Result<Laws, ScenarioError> {
        self.parking.checked(c)?;
        let (t, pp) = (&self.tracking, &self.pure_pursuit);
        t.checked(c)?;
        pp.checked(c)?;
        let tracking = TrackingSettings {
            kp: t.kp,
            kd: t.kd,
            switch_distance: t.switch_distance,
            speed_margin: t.speed_margin,
            lookahead: pp.lookahead,
            min_speed: pp.min_speed,
        };
        self.avoidance.checked(c)?;
        Ok((self.parking, tracking, self.avoidance))
    }

    /// The section that resolves to these laws, with `command`.
    pub fn frozen(command: Option<toml::Value>, laws: &Laws) -> Self {
        let (parking, t, avoidance) = *laws;
        Self {
            command,
            parking,
            tracking: TrackingSection {
                kp: t.kp,
                kd: t.kd,
                switch_distance: t.switch_distance,
                speed_margin: t.speed_margin,
            },
            pure_pursuit: PurePursuitSection {
                lookahead: t.lookahead,
                min_speed: t.min_speed,
            },
            avoidance,
        }
    }
}
