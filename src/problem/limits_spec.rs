//! The `[limits]` section: overrides of the robot's rate limits, applied to every joint.
//!
//! The paper's examples limit every joint to 0.25 rad/s while the robot file keeps its own
//! figures; this section lets a problem say so without a copy of the robot.

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::kinematics::JointKind;
use crate::robot::{JointLimits, Robot};

/// Largest rate, acceleration or jerk accepted (deg or length unit, per s^k).
const MAX_DERIVATIVE: f64 = 1e9;

/// `[limits]` as written: every field optional; a given field replaces that limit of every
/// joint. Revolute joints read deg/s, deg/s², deg/s³; prismatic joints the same numbers in
/// length unit/s, /s², /s³.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Largest |joint rate| (deg/s).
    pub velocity: Option<f64>,
    /// Largest |joint acceleration| (deg/s²).
    pub acceleration: Option<f64>,
    /// Largest |joint jerk| (deg/s³).
    pub jerk: Option<f64>,
}

impl LimitsSpec {
    /// Checks the overrides and writes them into every joint of `robot`.
    pub(crate) fn apply(&self, check: Checker<'_>, robot: &mut Robot) -> Result<()> {
        type Field = fn(&mut JointLimits) -> &mut f64;
        let fields: [(&str, Option<f64>, Field); 3] = [
            ("velocity", self.velocity, |l| &mut l.velocity),
            ("acceleration", self.acceleration, |l| &mut l.acceleration),
            ("jerk", self.jerk, |l| &mut l.jerk),
        ];
        for (name, value, field) in fields {
            let Some(value) = value else { continue };
            let value = check.positive(&format!("limits.{name}"), value, MAX_DERIVATIVE)?;
            for joint in &mut robot.joints {
                let converted = match joint.kind {
                    JointKind::Revolute => value.to_radians(),
                    JointKind::Prismatic => value,
                };
                *field(&mut joint.limits) = converted;
            }
        }
        Ok(())
    }
}
