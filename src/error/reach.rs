//! Why and by how much a pose is out of reach.

use std::fmt;

use crate::units::LengthUnit;

/// The step of the closed-form inverse kinematics at which a pose turned out unreachable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReachFailure {
    /// No table angle brings the tool point and the approach axis into one plane with the
    /// waist axis (the arm can only reach into such a plane). The distance is the least misfit
    /// `min over q1 of |A cos q1 + B sin q1 − K|`, a length.
    ArmPlane,
    /// The wrist-pitch axis lies beyond the reach of the shoulder–elbow pair; the distance is
    /// how far beyond `|a4| + |a5|`.
    BeyondReach,
    /// The wrist-pitch axis lies inside the inner reach `||a4| − |a5||` of the shoulder–elbow
    /// pair; the distance is how far inside.
    InsideReach,
}

/// A pose the inverse kinematics cannot reach, with the smallest shortfall over all branches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutOfReach {
    /// Which step failed (for the branch that came closest).
    pub failure: ReachFailure,
    /// How far out of reach (length unit, positive).
    pub distance: f64,
    /// The length unit, when the caller knows it (the chain alone does not).
    pub unit: Option<LengthUnit>,
}

impl OutOfReach {
    /// The same, with its length unit named.
    pub fn with_unit(self, unit: LengthUnit) -> Self {
        Self { unit: Some(unit), ..self }
    }
}

impl fmt::Display for OutOfReach {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = self.unit.map_or("length units", LengthUnit::symbol);
        let d = self.distance;
        match self.failure {
            ReachFailure::ArmPlane => write!(
                f,
                "pose out of reach at this tilt: no table angle brings the tool point and the approach axis into a plane through the waist axis (misfit {d:.4} {unit})"
            ),
            ReachFailure::BeyondReach => write!(
                f,
                "pose out of reach: the wrist-pitch axis is {d:.4} {unit} beyond the reach of the shoulder and elbow"
            ),
            ReachFailure::InsideReach => write!(
                f,
                "pose out of reach: the wrist-pitch axis is {d:.4} {unit} inside the inner reach of the shoulder and elbow"
            ),
        }
    }
}
