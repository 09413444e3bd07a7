//! Joint bounds for the numerical solver, and fitting closed-form angles into joint limits.

use std::f64::consts::TAU;

use crate::kinematics::{JointKind, JointVector};
use crate::robot::Robot;

/// Lower and upper bounds per joint (rad / length unit, padded); a joint whose bounds are
/// equal is held fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointBounds {
    /// Lowest value per joint.
    pub lower: JointVector,
    /// Highest value per joint.
    pub upper: JointVector,
}

impl JointBounds {
    /// The robot's position limits.
    pub fn from_robot(robot: &Robot) -> Self {
        let mut bounds = Self::unbounded();
        for (i, joint) in robot.joints.iter().enumerate() {
            bounds.lower[i] = joint.limits.min;
            bounds.upper[i] = joint.limits.max;
        }
        bounds
    }

    /// No bounds at all.
    pub fn unbounded() -> Self {
        Self {
            lower: JointVector::repeat(f64::NEG_INFINITY),
            upper: JointVector::repeat(f64::INFINITY),
        }
    }

    /// The same bounds with joint `joint` (0-based) held at `value` (rad / length unit).
    pub fn with_fixed(mut self, joint: usize, value: f64) -> Self {
        self.lower[joint] = value;
        self.upper[joint] = value;
        self
    }

    /// Whether joint `joint` is held fixed.
    pub fn is_fixed(&self, joint: usize) -> bool {
        self.lower[joint] == self.upper[joint]
    }

    /// `q` projected onto the bounds.
    pub fn clamp(&self, q: &JointVector) -> JointVector {
        q.zip_zip_map(&self.lower, &self.upper, |v, lo, hi| v.max(lo).min(hi))
    }
}

/// The joint of a solution that misses its limits by the most, when no 2π shift fits it in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitMiss {
    /// The joint (0-based).
    pub joint: usize,
    /// By how much its nearest representative lies outside the limits (rad / length unit).
    pub excess: f64,
}

/// `q` with every revolute angle shifted by a multiple of 2π into the robot's limits, choosing
/// per joint the representative nearest to `preferred` (rad / length unit); prismatic joints
/// are not shifted. Fails with the joint that misses by the most when some joint fits no
/// shift; a revolute joint's miss is its angular gap to the range, the nearer way round.
pub fn fit_to_limits(robot: &Robot, q: &JointVector, preferred: &JointVector) -> Result<JointVector, LimitMiss> {
    let mut fitted = *q;
    let mut worst: Option<LimitMiss> = None;
    for (i, joint) in robot.joints.iter().enumerate() {
        let (lo, hi) = (joint.limits.min, joint.limits.max);
        let value = q[i];
        let candidate = match joint.kind {
            JointKind::Prismatic => value,
            JointKind::Revolute => {
                // The shift nearest to `preferred`, then moved inward if it lies outside.
                let nearest = value + TAU * ((preferred[i] - value) / TAU).round();
                if nearest < lo {
                    nearest + TAU * ((lo - nearest) / TAU).ceil()
                } else if nearest > hi {
                    nearest - TAU * ((nearest - hi) / TAU).ceil()
                } else {
                    nearest
                }
            }
        };
        let excess = (lo - candidate).max(candidate - hi);
        if excess > 0.0 {
            let miss = match joint.kind {
                // Out of range either way: the smaller of the two gaps around the range.
                JointKind::Revolute => excess.min(TAU - (hi - lo) - excess),
                JointKind::Prismatic => excess,
            };
            if worst.is_none_or(|w| miss > w.excess) {
                worst = Some(LimitMiss { joint: i, excess: miss });
            }
        }
        fitted[i] = candidate;
    }
    match worst {
        Some(miss) => Err(miss),
        None => Ok(fitted),
    }
}
