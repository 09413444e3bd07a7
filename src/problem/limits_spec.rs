//! The `[limits]` section: overrides of the robot's rate limits, applied to every joint.
//!
//! The shipped paper examples limit every joint to 0.25 rad/s (this project's choice, like
//! their 0.5 in/s and dt = 0.04 s: the paper gives no rate limit) while the robot file keeps
//! its own figures; this section lets a problem say so without a copy of the robot.

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::kinematics::JointKind;
use crate::robot::{JointLimits, Robot};

/// Largest rate, acceleration or jerk accepted (deg or length unit, per s^k).
const MAX_DERIVATIVE: f64 = 1e9;
/// Smallest rate, acceleration or jerk limit accepted (deg or length unit, per s^k): at 1e-6
/// deg/s a joint needs eleven days per degree; such a value is a slip, not a limit.
const MIN_DERIVATIVE: f64 = 1e-6;
/// Revolute limits below this (deg/s^k) draw a warning: it is what a limit in rad/s^k (the
/// examples' 0.25 rad/s, our choice: the paper names no rate limit) looks like when written where deg/s^k are read.
const SLOW_DEG: f64 = 1.0;

/// The three limits a joint has beside its range: name, unit suffix (per s^k), accessor.
type Derivative = (&'static str, &'static str, fn(&mut JointLimits) -> &mut f64);
const DERIVATIVES: [Derivative; 3] = [
    ("velocity", "/s", |l| &mut l.velocity),
    ("acceleration", "/s^2", |l| &mut l.acceleration),
    ("jerk", "/s^3", |l| &mut l.jerk),
];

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
    /// The overrides, in the order of [`DERIVATIVES`].
    fn values(&self) -> [Option<f64>; 3] {
        [self.velocity, self.acceleration, self.jerk]
    }

    /// Checks the overrides and writes them into every joint of `robot`; returns the warnings
    /// about values that look like rad where deg are read.
    pub(crate) fn apply(&self, check: Checker<'_>, robot: &mut Robot) -> Result<Vec<String>> {
        let mut warnings = Vec::new();
        let revolute = robot.joints.iter().any(|j| j.kind == JointKind::Revolute);
        for ((name, per, field), value) in DERIVATIVES.into_iter().zip(self.values()) {
            let Some(value) = value else { continue };
            let path = format!("limits.{name}");
            let value = check.positive(&path, value, MAX_DERIVATIVE)?;
            warnings.extend(plausible(check, &path, value, per, revolute)?);
            for joint in &mut robot.joints {
                let converted = match joint.kind {
                    JointKind::Revolute => value.to_radians(),
                    JointKind::Prismatic => value,
                };
                *field(&mut joint.limits) = converted;
            }
        }
        Ok(warnings)
    }
}

/// Checks the robot's own rate, acceleration and jerk limits (those `overrides` does not
/// replace) against [`MIN_DERIVATIVE`]; returns one warning per limit that looks like rad
/// where deg are read, naming the first joint (and how many more) in `check`'s file.
pub(crate) fn check_robot_limits(check: Checker<'_>, robot: &Robot, overrides: Option<&LimitsSpec>) -> Result<Vec<String>> {
    let overridden = overrides.map_or([None; 3], LimitsSpec::values);
    let mut warnings = Vec::new();
    for ((name, per, field), overridden) in DERIVATIVES.into_iter().zip(overridden) {
        let mut slow = Vec::new();
        for (i, joint) in robot.joints.iter().enumerate() {
            let mut limits = joint.limits;
            let value = *field(&mut limits);
            let revolute = joint.kind == JointKind::Revolute;
            let written = if revolute { value.to_degrees() } else { value };
            let path = format!("robot.joints[{i}].limits.{name}");
            if let Some(warning) = plausible(check, &path, written, per, revolute)? {
                slow.push(warning);
            }
        }
        if overridden.is_none() && !slow.is_empty() {
            let more = slow.len() - 1;
            let mut warning = slow.swap_remove(0);
            if more > 0 {
                warning.push_str(&format!(" ({more} more joints alike)"));
            }
            warnings.push(warning);
        }
    }
    Ok(warnings)
}

/// Refuses a limit `value` (as written: deg or length unit, per s^k) below [`MIN_DERIVATIVE`];
/// for revolute joints, returns a warning when it is below [`SLOW_DEG`].
fn plausible(check: Checker<'_>, field: &str, value: f64, per: &str, revolute: bool) -> Result<Option<String>> {
    if value < MIN_DERIVATIVE {
        return Err(check.error(
            field,
            format!("{value:e} is implausibly small for a limit (at least {MIN_DERIVATIVE:e} deg{per} or length unit{per})"),
        ));
    }
    Ok((revolute && value < SLOW_DEG).then(|| {
        check
            .error(
                field,
                format!(
                    "{value} deg{per} is very slow ({:.4e} rad{per}); limits are read in deg{per}: {value} rad{per} would be {:.4} deg{per}",
                    value.to_radians(),
                    value.to_degrees()
                ),
            )
            .to_string()
    }))
}
