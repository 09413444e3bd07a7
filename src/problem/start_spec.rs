//! The `[start]` section: where a run begins in joint space.

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::kinematics::{JointKind, JointVector, Pose};
use crate::robot::Robot;

/// `[start]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// An explicit start configuration, one value per joint: deg for revolute joints, length
    /// unit for prismatic ones.
    pub joints: Option<Vec<f64>>,
}

/// How a run chooses its start configuration.
#[derive(Debug, Clone, PartialEq)]
pub enum StartRule {
    /// Start exactly here (rad / length unit, padded), already checked against the limits.
    Joints(JointVector),
}

impl StartRule {
    /// The start configuration (rad / length unit, padded) for a path whose first tool pose is
    /// `first_pose`.
    pub fn resolve(&self, _robot: &Robot, _first_pose: &Pose) -> Result<JointVector> {
        match self {
            Self::Joints(q) => Ok(*q),
        }
    }
}

impl StartSpec {
    /// Validates the section against `robot`.
    pub(crate) fn validate(&self, check: Checker<'_>, robot: &Robot) -> Result<StartRule> {
        let Some(values) = &self.joints else {
            return Err(check.error("start", "give the start configuration as `joints = [...]`"));
        };
        if values.len() != robot.dof() {
            return Err(check.error(
                "start.joints",
                format!("{} values, but the robot has {} joints", values.len(), robot.dof()),
            ));
        }
        let mut q = JointVector::zeros();
        for (i, (&value, joint)) in values.iter().zip(&robot.joints).enumerate() {
            let field = format!("start.joints[{i}]");
            let value = check.finite(&field, value, 1e6)?;
            q[i] = match joint.kind {
                JointKind::Revolute => value.to_radians(),
                JointKind::Prismatic => value,
            };
            let limits = joint.limits;
            if q[i] < limits.min || q[i] > limits.max {
                let (shown, unit, scale) = match joint.kind {
                    JointKind::Revolute => (value, "deg", 180.0 / std::f64::consts::PI),
                    JointKind::Prismatic => (value, robot.length_unit.symbol(), 1.0),
                };
                return Err(check.error(
                    field,
                    format!(
                        "{shown} {unit} is outside the limits of `{}` [{}, {}] {unit}",
                        joint.name.escape_debug(),
                        limits.min * scale,
                        limits.max * scale
                    ),
                ));
            }
        }
        Ok(StartRule::Joints(q))
    }
}
