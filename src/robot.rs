//! The validated robot model: a kinematic chain with named joints and their limits.

use crate::error::Result;
use crate::kinematics::{Chain, Configuration, JointKind, SingularStateCheck, paper_singular_states};
use crate::units::LengthUnit;

/// A limit counts as exceeded when passed by more than this fraction of its size (at least
/// of 1): the projection scheme's gain puts a joint exactly on its rate limit, up to round-off.
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// What round-off may add to a limit of size `limit` before it counts as exceeded (same unit):
/// [`LIMIT_TOLERANCE`] of it, at least of 1.
pub fn limit_allowance(limit: f64) -> f64 {
    LIMIT_TOLERANCE * limit.abs().max(1.0)
}

/// Which side of a joint's range a violation is on (for rates: positive or negative).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// Below the minimum (a rate below −limit).
    Min,
    /// Above the maximum (a rate above +limit).
    Max,
}

impl Bound {
    /// `min` or `max`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Min => "min",
            Self::Max => "max",
        }
    }
}

/// How one joint exceeded a limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointViolation {
    /// The joint (0-based).
    pub joint: usize,
    /// Number of records at which it is beyond the limit.
    pub steps: usize,
    /// Its largest excess (rad / length unit, or per s for rates).
    pub worst: f64,
    /// The record of the largest excess.
    pub worst_step: usize,
    /// The side of the largest excess.
    pub bound: Bound,
}

/// How often and how badly one kind of limit (position or rate) was exceeded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Violations {
    /// Number of records at which at least one joint is beyond the limit.
    pub steps: usize,
    /// Every joint that went beyond, in joint order.
    pub joints: Vec<JointViolation>,
}

impl Violations {
    /// The joint with the largest excess, if any exceeded the limit.
    pub fn worst(&self) -> Option<&JointViolation> {
        self.joints.iter().fold(None, |worst: Option<&JointViolation>, v| match worst {
            Some(w) if w.worst >= v.worst => Some(w),
            _ => Some(v),
        })
    }

    /// Counts the excesses of one record: `excess(j)` is joint `j`'s signed excess over its
    /// limit and the side, `allowance(j)` what round-off may add.
    fn add_record(
        &mut self,
        step: usize,
        dof: usize,
        excess: impl Fn(usize) -> (f64, Bound),
        allowance: impl Fn(usize) -> f64,
    ) {
        let mut any = false;
        for joint in 0..dof {
            let (amount, bound) = excess(joint);
            if amount <= allowance(joint) {
                continue;
            }
            any = true;
            match self.joints.iter_mut().find(|v| v.joint == joint) {
                Some(v) => {
                    v.steps += 1;
                    if amount > v.worst {
                        (v.worst, v.worst_step, v.bound) = (amount, step, bound);
                    }
                }
                None => {
                    self.joints.push(JointViolation { joint, steps: 1, worst: amount, worst_step: step, bound });
                }
            }
        }
        self.steps += usize::from(any);
    }
}

/// Position, rate, acceleration and jerk limits of one joint, in rad (revolute) or length unit
/// (prismatic) and their time derivatives (per s, s², s³).
///
/// A rate, acceleration or jerk limit the robot file does not give (a URDF has no acceleration
/// or jerk limits) is infinite until the problem's `[limits]` sets it; a run refuses such a
/// robot, naming the joint ([`Robot::missing_limit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position (rad / length unit).
    pub min: f64,
    /// Highest position (rad / length unit).
    pub max: f64,
    /// Largest |rate| (rad/s / length unit/s).
    pub velocity: f64,
    /// Largest |acceleration| (rad/s² / length unit/s²).
    pub acceleration: f64,
    /// Largest |jerk| (rad/s³ / length unit/s³).
    pub jerk: f64,
}

/// One joint of the chain, as the problem file names it.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The joint's name (unique within the robot).
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Whether the joint belongs to the workpiece positioner (rather than the arm).
    pub positioner: bool,
    /// Its limits.
    pub limits: JointLimits,
}

/// A robot–positioner system as one serial chain, base (table) frame first.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Human-readable name.
    pub name: String,
    /// Unit of every length of this robot.
    pub length_unit: LengthUnit,
    /// The kinematic chain (from a DH table or a URDF).
    pub chain: Chain,
    /// The joints, in chain order.
    pub joints: Vec<Joint>,
}

impl Robot {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The kinematics at `q` (rad / length unit); fails when `q` has the wrong length.
    pub fn configuration(&self, q: &[f64]) -> Result<Configuration> {
        Ok(Configuration::new(&self.chain, &self.chain.joint_vector(q)?))
    }

    /// The index among the chain's frames `0..=n` of the world (floor) frame: the frame after
    /// the positioner's joints, which lead the chain (0 when the chain does not start with
    /// one). Gravity and the 3-D view are given in it.
    pub fn world_frame(&self) -> usize {
        self.joints.iter().take_while(|joint| joint.positioner).count()
    }

    /// A length that sets the scale of the robot (length unit), at least 1: the sum of |a| and
    /// |d| over the DH rows, see [`Chain::length_scale`].
    pub fn length_scale(&self) -> f64 {
        self.chain.length_scale()
    }

    /// An upper bound on the distance of the tool point from the base origin (length unit):
    /// the sum of the lengths of the chain's fixed offsets (`sqrt(a² + d²)` per DH row), a
    /// prismatic joint's travel added along its axis at the end of its range that makes the
    /// offset longer. No configuration puts the tool point farther out (triangle inequality), so
    /// a seam point beyond it is out of reach whatever the orientation.
    pub fn reach(&self) -> f64 {
        let base = self.chain.joints()[0].fixed.translation.vector.norm();
        let links: f64 = self
            .joints
            .iter()
            .enumerate()
            .map(|(i, joint)| {
                let offset = self.chain.offset_after(i);
                match joint.kind {
                    JointKind::Revolute => offset.norm(),
                    JointKind::Prismatic => {
                        let along = |q: f64| offset.xy().norm().hypot(offset.z + q);
                        along(joint.limits.min).max(along(joint.limits.max))
                    }
                }
            })
            .sum();
        base + links
    }

    /// The second positioner joint (0-based), which problem files and `ik --tilt` call the
    /// tilt; `None` when the robot has fewer than two positioner joints.
    pub fn tilt_joint(&self) -> Option<usize> {
        self.joints.iter().enumerate().filter(|(_, j)| j.positioner).nth(1).map(|(i, _)| i)
    }

    /// The first joint that lacks one of `needed` limits (`"velocity"`, `"acceleration"`,
    /// `"jerk"`), as a message naming the joint, the limit and how to give it.
    pub fn missing_limit(&self, needed: &[&str]) -> Option<String> {
        self.joints.iter().find_map(|joint| {
            let limits = joint.limits;
            let missing = needed.iter().find(|name| {
                let value = match **name {
                    "velocity" => limits.velocity,
                    "acceleration" => limits.acceleration,
                    _ => limits.jerk,
                };
                !value.is_finite()
            })?;
            Some(format!(
                "joint `{}` has no {missing} limit (a URDF gives none for acceleration and jerk): set it for every joint with [limits] {missing} = ...",
                joint.name.escape_debug()
            ))
        })
    }

    /// The joints the paper's singular states refer to, as 0-based indices `(table, waist,
    /// roll)`: the first positioner joint, the first arm joint and the last joint. `None` when
    /// the robot has no positioner joint, no arm joint, or the last joint is not a revolute arm
    /// joint.
    pub fn singular_state_axes(&self) -> Option<(usize, usize, usize)> {
        let table = self.joints.iter().position(|j| j.positioner)?;
        let waist = self.joints.iter().position(|j| !j.positioner)?;
        let roll = self.dof() - 1;
        let last = &self.joints[roll];
        let revolute = |i: usize| self.joints[i].kind == JointKind::Revolute;
        (!last.positioner && roll != waist && revolute(table) && revolute(waist) && revolute(roll))
            .then_some((table, waist, roll))
    }

    /// How close `configuration` is to each of the paper's singular states, or `None` when the
    /// robot does not have the roles those states refer to.
    pub fn singular_states(&self, configuration: &Configuration) -> Option<[SingularStateCheck; 3]> {
        let (table, waist, roll) = self.singular_state_axes()?;
        Some(paper_singular_states(configuration.frames(), table, waist, roll, self.length_scale()))
    }

    /// How often and how badly the states `(q, qd)` (one per record, rad / length unit and
    /// per s) pass the joints' position and rate limits, beyond [`limit_allowance`] of the
    /// limit passed: `(position violations, rate violations)`, "steps" counted in records.
    pub fn limit_violations<'a>(&self, states: impl IntoIterator<Item = (&'a [f64], &'a [f64])>) -> (Violations, Violations) {
        let dof = self.dof();
        let limits = |j: usize| &self.joints[j].limits;
        let mut position = Violations::default();
        let mut rate = Violations::default();
        for (step, (q, qd)) in states.into_iter().enumerate() {
            position.add_record(
                step,
                dof,
                |j| {
                    let (below, above) = (limits(j).min - q[j], q[j] - limits(j).max);
                    if below > above { (below, Bound::Min) } else { (above, Bound::Max) }
                },
                |j| limit_allowance(if q[j] < limits(j).min { limits(j).min } else { limits(j).max }),
            );
            rate.add_record(
                step,
                dof,
                |j| (qd[j].abs() - limits(j).velocity, if qd[j] < 0.0 { Bound::Min } else { Bound::Max }),
                |j| limit_allowance(limits(j).velocity),
            );
        }
        (position, rate)
    }

    /// Names of the joints that violate their position limits at `q`, with the amount
    /// (rad / length unit, positive).
    pub fn position_limit_violations(&self, q: &[f64]) -> Vec<(usize, f64)> {
        self.joints
            .iter()
            .zip(q)
            .enumerate()
            .filter_map(|(i, (joint, &value))| {
                let excess = (joint.limits.min - value).max(value - joint.limits.max);
                (excess > 0.0).then_some((i, excess))
            })
            .collect()
    }
}
