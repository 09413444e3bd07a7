//! The `[robot]` section of a problem file and its validation into a [`Robot`].

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::kinematics::{Chain, DhRow, JointKind, MAX_JOINTS};
use crate::robot::{Joint, JointLimits, Robot};
use crate::units::LengthUnit;

/// Largest |length| accepted anywhere (length unit).
pub(super) const MAX_LENGTH: f64 = 1e6;
/// Largest |angle| accepted anywhere (deg): ten turns.
pub(super) const MAX_ANGLE_DEG: f64 = 3600.0;
/// Largest rate, acceleration or jerk limit accepted (deg or length unit, per s^k).
const MAX_DERIVATIVE: f64 = 1e9;

/// `[robot]`: a serial chain of standard DH rows, base (table) frame first.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Human-readable name.
    pub name: String,
    /// Unit of every length in the file: `in`, `mm` or `m`.
    pub length_unit: LengthUnit,
    /// The joints, base to tool: `[[robot.joints]]`.
    pub joints: Vec<JointSpec>,
}

/// `[[robot.joints]]`: one DH row `A = Rz(theta) Tz(d) Tx(a) Rx(alpha)` and its joint.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Unique joint name.
    pub name: String,
    /// `revolute` (default) or `prismatic`.
    #[serde(default = "revolute")]
    pub kind: JointKind,
    /// Whether the joint belongs to the positioner (default false).
    #[serde(default)]
    pub positioner: bool,
    /// Link length (length unit).
    pub a: f64,
    /// Link twist (deg).
    pub alpha: f64,
    /// Link offset (length unit); the joint variable is added to it for prismatic joints.
    pub d: f64,
    /// Joint angle offset (deg, default 0); the joint variable is added to it for revolute joints.
    #[serde(default)]
    pub theta_offset: f64,
    /// The joint's limits.
    pub limits: LimitSpec,
}

/// `limits = { ... }`: position range and the largest rate, acceleration and jerk, in deg
/// (revolute) or length unit (prismatic), per s, s², s³.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitSpec {
    /// Lowest position (deg / length unit).
    pub min: f64,
    /// Highest position (deg / length unit).
    pub max: f64,
    /// Largest |rate| (deg/s / length unit/s).
    pub velocity: f64,
    /// Largest |acceleration| (deg/s² / length unit/s²).
    pub acceleration: f64,
    /// Largest |jerk| (deg/s³ / length unit/s³).
    pub jerk: f64,
}

fn revolute() -> JointKind {
    JointKind::Revolute
}

impl RobotSpec {
    /// Validates the spec and converts it to a [`Robot`] (angles to rad).
    pub(crate) fn validate(&self, check: Checker<'_>, prefix: &str) -> Result<Robot> {
        if self.name.trim().is_empty() {
            return Err(check.error(format!("{prefix}.name"), "must not be empty"));
        }
        if self.joints.is_empty() {
            return Err(check.error(format!("{prefix}.joints"), "the chain has no DH rows"));
        }
        if self.joints.len() > MAX_JOINTS {
            return Err(check.error(
                format!("{prefix}.joints"),
                format!("{} joints, at most {MAX_JOINTS} are supported", self.joints.len()),
            ));
        }
        let mut rows = Vec::with_capacity(self.joints.len());
        let mut joints = Vec::with_capacity(self.joints.len());
        for (i, spec) in self.joints.iter().enumerate() {
            let field = format!("{prefix}.joints[{i}]");
            if spec.name.trim().is_empty() {
                return Err(check.error(format!("{field}.name"), "must not be empty"));
            }
            if let Some(first) = self.joints[..i].iter().position(|j| j.name == spec.name) {
                return Err(check.error(
                    format!("{field}.name"),
                    format!("`{}` is already the name of joints[{first}]", spec.name.escape_debug()),
                ));
            }
            rows.push(DhRow {
                a: check.finite(&format!("{field}.a"), spec.a, MAX_LENGTH)?,
                alpha: check.finite(&format!("{field}.alpha"), spec.alpha, MAX_ANGLE_DEG)?.to_radians(),
                d: check.finite(&format!("{field}.d"), spec.d, MAX_LENGTH)?,
                theta_offset: check
                    .finite(&format!("{field}.theta_offset"), spec.theta_offset, MAX_ANGLE_DEG)?
                    .to_radians(),
                kind: spec.kind,
            });
            joints.push(Joint {
                name: spec.name.clone(),
                kind: spec.kind,
                positioner: spec.positioner,
                limits: spec.limits.validate(check, &format!("{field}.limits"), spec.kind)?,
            });
        }
        Ok(Robot {
            name: self.name.clone(),
            length_unit: self.length_unit,
            chain: Chain::new(&rows)?,
            joints,
        })
    }
}

impl LimitSpec {
    /// Validates the limits of a joint of `kind` and converts degrees to rad.
    fn validate(&self, check: Checker<'_>, field: &str, kind: JointKind) -> Result<JointLimits> {
        let (magnitude, scale) = match kind {
            JointKind::Revolute => (MAX_ANGLE_DEG, std::f64::consts::PI / 180.0),
            JointKind::Prismatic => (MAX_LENGTH, 1.0),
        };
        let min = check.finite(&format!("{field}.min"), self.min, magnitude)?;
        let max = check.finite(&format!("{field}.max"), self.max, magnitude)?;
        if min >= max {
            return Err(check.error(
                format!("{field}.min"),
                format!("min {min} must be below max {max}"),
            ));
        }
        let positive = |name: &str, value: f64| {
            check.positive(&format!("{field}.{name}"), value, MAX_DERIVATIVE).map(|v| v * scale)
        };
        Ok(JointLimits {
            min: min * scale,
            max: max * scale,
            velocity: positive("velocity", self.velocity)?,
            acceleration: positive("acceleration", self.acceleration)?,
            jerk: positive("jerk", self.jerk)?,
        })
    }
}
