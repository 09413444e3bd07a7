//! The `[start]` section: where a run begins in joint space.
//!
//! Either an explicit joint vector, or the inverse kinematics of the path's first pose with the
//! positioner tilt (the second positioner joint) fixed and a rule that picks one solution:
//!
//! ```toml
//! [start]
//! joints = [169.593, 0, -28.467, -106.561, -172.988, 99.549, 38.874]   # deg / length unit
//! # or
//! tilt = 0.0                       # deg
//! choose = "max_manipulability"    # or "best_run", or: nearest_to = [170, 0, -30, -105, -175, 100, 40]
//! allow_singular = false           # default: a singular start is refused
//! ```

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::ik::{SolutionChoice, TILT_JOINT};
use crate::kinematics::{JointKind, JointVector};
use crate::robot::Robot;
pub use crate::run_problem::StartRule;

/// `[start]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// An explicit start configuration, one value per joint: deg for revolute joints, length
    /// unit for prismatic ones.
    pub joints: Option<Vec<f64>>,
    /// Or: solve the inverse kinematics of the path's first pose (closed form where the chain
    /// allows, numerical otherwise) with the positioner tilt at this angle (deg), or at any
    /// tilt (`"any"`).
    pub tilt: Option<TiltSpec>,
    /// With `tilt`: take the solution with the highest manipulability (`max_manipulability`),
    /// or the one whose run is best (`best_run`, see [`crate::start_rule`]).
    pub choose: Option<ChooseSpec>,
    /// With `tilt`: take the solution nearest this configuration (deg / length unit).
    pub nearest_to: Option<Vec<f64>>,
    /// Run even when the start configuration is singular (its Jacobian rank-deficient); by
    /// default `run` refuses such a start, naming the singular state and σ_min.
    #[serde(default)]
    pub allow_singular: bool,
}

/// `tilt = <deg>` or `tilt = "any"`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TiltSpec {
    /// This tilt (deg).
    Degrees(f64),
    /// Any tilt within the limits: the start is searched over the tilt too.
    Any,
}

impl<'de> Deserialize<'de> for TiltSpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = TiltSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a tilt in degrees or \"any\"")
            }
            fn visit_f64<E: serde::de::Error>(self, value: f64) -> std::result::Result<TiltSpec, E> {
                Ok(TiltSpec::Degrees(value))
            }
            fn visit_i64<E: serde::de::Error>(self, value: i64) -> std::result::Result<TiltSpec, E> {
                Ok(TiltSpec::Degrees(value as f64))
            }
            fn visit_str<E: serde::de::Error>(self, value: &str) -> std::result::Result<TiltSpec, E> {
                match value {
                    "any" => Ok(TiltSpec::Any),
                    other => Err(E::custom(format!("`{other}` is neither a tilt in degrees nor \"any\""))),
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// The values `choose` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChooseSpec {
    /// The solution with the highest manipulability.
    MaxManipulability,
    /// The solution from which the controller's run is best (see [`crate::start_rule`]).
    BestRun,
}

impl StartSpec {
    /// Validates the section against `robot`.
    pub(crate) fn validate(&self, check: Checker<'_>, robot: &Robot) -> Result<StartRule> {
        match (&self.joints, self.tilt) {
            (Some(values), None) => {
                if self.choose.is_some() || self.nearest_to.is_some() {
                    let field = if self.choose.is_some() { "start.choose" } else { "start.nearest_to" };
                    return Err(check.error(field, "only with `tilt`; `joints` already fixes the start"));
                }
                let q = joint_values(check, robot, "start.joints", values)?;
                check_limits(check, robot, values, &q)?;
                Ok(StartRule::Joints(q))
            }
            (None, Some(TiltSpec::Degrees(tilt))) => self.validate_inverse_kinematics(check, robot, tilt),
            (None, Some(TiltSpec::Any)) => {
                let lowest = robot.joints.get(TILT_JOINT).map_or(0.0, |j| j.limits.min.to_degrees());
                match self.validate_inverse_kinematics(check, robot, lowest)? {
                    StartRule::InverseKinematics { choice, .. } => Ok(StartRule::AnyTilt { choice }),
                    StartRule::BestRun { .. } => Err(check.error(
                        "start.choose",
                        "`best_run` plans from every solution at one tilt; with `tilt = \"any\"` use `max_manipulability` or `nearest_to` (or `--controller global`)",
                    )),
                    other => Ok(other),
                }
            }
            (Some(_), Some(_)) => Err(check.error("start.tilt", "give either `joints` or `tilt`, not both")),
            (None, None) => Err(check.error(
                "start",
                "give the start configuration as `joints = [...]`, or `tilt = <deg>` with a choice rule",
            )),
        }
    }

    fn validate_inverse_kinematics(&self, check: Checker<'_>, robot: &Robot, tilt_deg: f64) -> Result<StartRule> {
        let tilt_joint = robot.tilt_joint().ok_or_else(|| {
            check.error("start.tilt", "the robot has no second positioner joint (the tilt) to hold")
        })?;
        let tilt = check.finite("start.tilt", tilt_deg, 3600.0)?.to_radians();
        let joint = &robot.joints[tilt_joint];
        if tilt < joint.limits.min || tilt > joint.limits.max {
            return Err(check.error(
                "start.tilt",
                format!(
                    "{tilt_deg} deg is outside the limits of `{}` [{}, {}] deg",
                    joint.name.escape_debug(),
                    joint.limits.min.to_degrees(),
                    joint.limits.max.to_degrees()
                ),
            ));
        }
        let choice = match (self.choose, &self.nearest_to) {
            (Some(ChooseSpec::BestRun), None) => return Ok(StartRule::BestRun { tilt, tilt_joint }),
            (Some(ChooseSpec::MaxManipulability), None) => SolutionChoice::MaxManipulability,
            (None, Some(values)) => {
                SolutionChoice::NearestTo(joint_values(check, robot, "start.nearest_to", values)?)
            }
            (Some(_), Some(_)) => {
                return Err(check.error("start.nearest_to", "give either `choose` or `nearest_to`, not both"));
            }
            (None, None) => {
                return Err(check.error(
                    "start.choose",
                    "with `tilt`, give `choose = \"max_manipulability\"`, `choose = \"best_run\"` or `nearest_to = [...]`",
                ));
            }
        };
        Ok(StartRule::InverseKinematics { tilt, choice })
    }
}

/// `values` (deg for revolute joints, length unit for prismatic ones) as a padded joint vector
/// in rad / length unit, one per joint of `robot`.
fn joint_values(check: Checker<'_>, robot: &Robot, field: &str, values: &[f64]) -> Result<JointVector> {
    if values.len() != robot.dof() {
        return Err(check.error(
            field,
            format!("{} values, but the robot has {} joints", values.len(), robot.dof()),
        ));
    }
    let mut q = JointVector::zeros();
    for (i, (&value, joint)) in values.iter().zip(&robot.joints).enumerate() {
        let value = check.finite(&format!("{field}[{i}]"), value, 1e6)?;
        q[i] = match joint.kind {
            JointKind::Revolute => value.to_radians(),
            JointKind::Prismatic => value,
        };
    }
    Ok(q)
}

/// Checks an explicit start configuration `q` (converted from `values` as written) against the
/// joint limits.
fn check_limits(check: Checker<'_>, robot: &Robot, values: &[f64], q: &JointVector) -> Result<()> {
    for (i, joint) in robot.joints.iter().enumerate() {
        let limits = joint.limits;
        if q[i] < limits.min || q[i] > limits.max {
            let (unit, scale) = match joint.kind {
                JointKind::Revolute => ("deg", 180.0 / std::f64::consts::PI),
                JointKind::Prismatic => (robot.length_unit.symbol(), 1.0),
            };
            return Err(check.error(
                format!("start.joints[{i}]"),
                format!(
                    "{} {unit} is outside the limits of `{}` [{}, {}] {unit}",
                    values[i],
                    joint.name.escape_debug(),
                    limits.min * scale,
                    limits.max * scale
                ),
            ));
        }
    }
    Ok(())
}
