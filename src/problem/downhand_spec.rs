//! The `[downhand]` section: gravity, the bound on the torch's angle to it, and the pull
//! toward it (see [`crate::downhand`]).

use nalgebra::Vector3;
use serde::Deserialize;

use super::parse::Checker;
use crate::downhand::Downhand;
use crate::error::{Error, Result};
use crate::map::DownhandReach;
use crate::robot::Robot;

/// Largest `weight` accepted (s).
const MAX_WEIGHT: f64 = 1e6;
/// Largest |gravity component| accepted (any unit: only the direction counts).
const MAX_GRAVITY: f64 = 1e9;

/// `[downhand]` as written.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DownhandSpec {
    /// Direction of gravity in the world frame (the frame after the leading positioner
    /// joints, fixed to the floor); any length, not zero. Default `[0, 0, -1]`.
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// The largest angle between the torch axis and gravity (deg), in (0, 180).
    pub max_angle_deg: f64,
    /// Weight of the pull toward gravity inside the bound (s), ≥ 0. Default 0 (no pull).
    #[serde(default)]
    pub weight: f64,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

impl DownhandSpec {
    /// The validated bound for `robot`, naming the first bad field (`downhand.gravity`, ...).
    pub(crate) fn validate(&self, check: Checker<'_>, robot: &Robot) -> Result<Downhand> {
        for (i, &component) in self.gravity.iter().enumerate() {
            check.finite(&format!("downhand.gravity[{i}]"), component, MAX_GRAVITY)?;
        }
        let gravity = Vector3::from(self.gravity);
        let length = gravity.norm();
        if length < 1e-12 {
            return Err(check.error("downhand.gravity", "must not be the zero vector: it gives gravity's direction"));
        }
        let max_angle = check.positive("downhand.max_angle_deg", self.max_angle_deg, 180.0)?;
        if max_angle >= 180.0 {
            return Err(check.error("downhand.max_angle_deg", format!("{max_angle} must be below 180")));
        }
        let weight = check.finite("downhand.weight", self.weight, MAX_WEIGHT)?;
        if weight < 0.0 {
            return Err(check.error("downhand.weight", format!("must not be negative, got {weight}")));
        }
        Ok(Downhand {
            gravity: gravity / length,
            max_angle: max_angle.to_radians(),
            weight,
            world_frame: robot.world_frame(),
        })
    }
}

/// `[map.downhand]` of a map file: gravity, the bound to draw and the tilt scan's step.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DownhandReachSpec {
    /// Direction of gravity in the world frame, as in `[downhand]`. Default `[0, 0, -1]`.
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// The bound drawn on the map (deg), in (0, 180).
    pub max_angle_deg: f64,
    /// Step of the tilt scan (deg), in (0, 90]. Default 1.
    #[serde(default = "default_tilt_step")]
    pub tilt_step_deg: f64,
}

fn default_tilt_step() -> f64 {
    1.0
}

impl DownhandReachSpec {
    /// The validated request for `robot`, naming the first bad field (`map.downhand....`).
    pub(crate) fn validate(&self, check: Checker<'_>, robot: &Robot) -> Result<DownhandReach> {
        let bound = DownhandSpec { gravity: self.gravity, max_angle_deg: self.max_angle_deg, weight: 0.0 };
        let downhand = bound.validate(check, robot).map_err(|error| match error {
            Error::InvalidField { file, field, reason } => Error::InvalidField { file, field: format!("map.{field}"), reason },
            other => other,
        })?;
        let step = check.positive("map.downhand.tilt_step_deg", self.tilt_step_deg, 90.0)?;
        Ok(DownhandReach { downhand, tilt_step: step.to_radians() })
    }
}
