//! Map files: TOML text → serde spec → validated [`MapProblem`] (the robot and one
//! [`MapDefinition`]).
//!
//! ```toml
//! robot_file = "../rhino_xr3_positioner.toml"   # or an inline [robot]
//!
//! [map]
//! title = "Case 1: X–Y section on the table"
//! branch = "max_manipulability"                 # or "continuous" (needs [map.reference])
//! singular_threshold = 10.0                     # length³; default 2 % of the largest w
//! levels = [100.0, 200.0]                       # optional iso-levels (length³)
//! family_table_angle = 0.0                      # optional: a degenerate pose's family is
//!                                               # taken at this table angle (deg)
//!
//! [map.section]                                 # or [map.joint_orientation]
//! fixed = "z"
//! at = 2.0                                      # length unit
//! x = { min = -8.0, max = 8.0, points = 81 }
//! y = { min = -8.0, max = 8.0, points = 81 }
//! orientation = [0.0, -45.0, 0.0]               # alpha, beta, gamma (deg), R = Rz Ry Rx
//! tilt = 0.0                                    # deg
//! ```

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use super::parse::{Checker, parse_toml, show};
use super::robot_spec::{MAX_ANGLE_DEG, MAX_LENGTH, RobotSpec};
use super::{Origin, load_robot};
use crate::error::{Error, Result};
use crate::ik::{ClosedForm, TILT_JOINT};
use crate::kinematics::{JointKind, JointVector};
use crate::map::{BranchRule, Coordinate, GridAxis, MapDefinition, MapKind, Quantity};
use crate::robot::Robot;

/// Most grid values along one axis.
const MAX_POINTS: usize = 2001;

/// The whole map file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapFileSpec {
    /// The robot, inline.
    pub robot: Option<RobotSpec>,
    /// Or a file (relative to this one) whose `[robot]` section is the robot.
    pub robot_file: Option<String>,
    /// The map.
    pub map: MapSpec,
}

/// `[map]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Title of the plot, naming the case.
    pub title: String,
    /// A section of the work space.
    pub section: Option<SectionSpec>,
    /// Or a map over the tool angle β and the tilt at one tool point.
    pub joint_orientation: Option<JointOrientationSpec>,
    /// Which solution each point reports (default `max_manipulability`).
    #[serde(default)]
    pub branch: BranchSpec,
    /// The reference of `branch = "continuous"`.
    pub reference: Option<ReferenceSpec>,
    /// Table angle (deg) at which a degenerate pose's family is taken.
    pub family_table_angle: Option<f64>,
    /// Manipulability (length³) below which a point counts as singular.
    pub singular_threshold: Option<f64>,
    /// Iso-levels (length³, increasing).
    pub levels: Option<Vec<f64>>,
    /// `[map.downhand]`: also map the positioner's downhand reach over the section.
    pub downhand: Option<super::DownhandReachSpec>,
}

/// `branch = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BranchSpec {
    /// The solution of highest manipulability.
    #[default]
    MaxManipulability,
    /// The branch continuous with `[map.reference]`.
    Continuous,
}

/// `{ min = ..., max = ..., points = ... }`: an axis of the grid (length unit or deg).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of values, `min` and `max` included.
    pub points: usize,
}

/// `[map.section]`: the plane `fixed = at` with the tool orientation and the tilt fixed.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionSpec {
    /// `x`, `y` or `z`.
    pub fixed: Coordinate,
    /// Its value (length unit).
    pub at: f64,
    /// Range of X, unless X is fixed.
    pub x: Option<RangeSpec>,
    /// Range of Y, unless Y is fixed.
    pub y: Option<RangeSpec>,
    /// Range of Z, unless Z is fixed.
    pub z: Option<RangeSpec>,
    /// `[alpha, beta, gamma]` (deg), `R = Rz(alpha) Ry(beta) Rx(gamma)` in the table frame.
    pub orientation: [f64; 3],
    /// Positioner tilt (deg).
    pub tilt: f64,
}

/// `[map.joint_orientation]`: β (horizontal) against the tilt (vertical) at one tool point.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointOrientationSpec {
    /// Tool point `[x, y, z]` (length unit).
    pub position: [f64; 3],
    /// Euler angle α (deg).
    pub alpha: f64,
    /// Euler angle γ (deg).
    pub gamma: f64,
    /// Range of the tool angle β (deg).
    pub beta: RangeSpec,
    /// Range of the tilt (deg).
    pub tilt: RangeSpec,
}

/// `[map.reference]`: where the continuous branch starts.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Map coordinates `[horizontal, vertical]` (length unit / deg); the nearest grid point is
    /// the reference point.
    pub at: [f64; 2],
    /// Reference configuration (deg for revolute joints, length unit for prismatic ones).
    pub q: Vec<f64>,
}

/// A validated map file: the robot and the map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapProblem {
    /// Where it was read from.
    pub origin: Origin,
    /// The robot–positioner chain and its limits.
    pub robot: Robot,
    /// The map.
    pub map: MapDefinition,
    /// `[map.downhand]`: the downhand reach to map over the same section, when asked for.
    pub downhand: Option<crate::map::DownhandReach>,
}

impl MapProblem {
    /// Reads and validates a map file from disk.
    pub fn from_file(path: &Path) -> Result<Self> {
        let origin = Origin::File(path.to_path_buf());
        let text = origin.read()?;
        Self::from_text(&text, origin)
    }

    /// Validates map-file `text` that came from `origin` (used to resolve `robot_file`).
    pub fn from_text(text: &str, origin: Origin) -> Result<Self> {
        let file = origin.display_name();
        let check = Checker { file: &file };
        let spec: MapFileSpec = parse_toml(text, &file)?;
        let robot = load_robot(spec.robot.as_ref(), spec.robot_file.as_deref(), &origin, check)?;
        // Chains without the closed form are mapped through the numerical inverse kinematics,
        // which neither detects a degenerate pose's family nor searches the tilt fast enough.
        if let Err(Error::ClosedFormNotApplicable { reason }) = ClosedForm::new(&robot.chain) {
            let needs = |field: &str| {
                check.error(field, format!("needs the closed-form inverse kinematics, which does not apply to this chain: {reason}"))
            };
            if spec.map.family_table_angle.is_some() {
                return Err(needs("map.family_table_angle"));
            }
            if spec.map.downhand.is_some() {
                return Err(needs("map.downhand"));
            }
            if robot.tilt_joint().is_none() {
                return Err(check.error("robot", "maps hold the positioner tilt (the second positioner joint) fixed, and this robot has fewer than two positioner joints"));
            }
        }
        let map = spec.map.validate(check, &robot)?;
        let downhand = spec.map.downhand.map(|d| d.validate(check, &robot)).transpose()?;
        if downhand.is_some() && !matches!(map.kind, crate::map::MapKind::Section { .. }) {
            return Err(check.error("map.downhand", "needs a [map.section]: the downhand reach searches the tilt, which a beta-tilt map has as an axis"));
        }
        Ok(Self { origin, robot, map, downhand })
    }
}

impl MapSpec {
    fn validate(&self, check: Checker<'_>, robot: &Robot) -> Result<MapDefinition> {
        if self.title.trim().is_empty() {
            return Err(check.error("map.title", "must not be empty"));
        }
        // The closed form's tilt is joint 2 by its structure; the numerical one's the second
        // positioner joint (checked to exist).
        let tilt_joint = match ClosedForm::new(&robot.chain) {
            Ok(_) => &robot.joints[TILT_JOINT],
            Err(_) => &robot.joints[robot.tilt_joint().unwrap_or(TILT_JOINT)],
        };
        let tilt_limits = tilt_joint.limits;
        let within_tilt = |field: &str, tilt_deg: f64| {
            let tilt = tilt_deg.to_radians();
            if tilt < tilt_limits.min - 1e-12 || tilt > tilt_limits.max + 1e-12 {
                return Err(check.error(
                    field,
                    format!(
                        "tilt {} deg is outside the limits of `{}` ({} to {} deg)",
                        show(tilt_deg),
                        tilt_joint.name.escape_debug(),
                        show(tilt_limits.min.to_degrees()),
                        show(tilt_limits.max.to_degrees())
                    ),
                ));
            }
            Ok(tilt)
        };
        let (kind, horizontal, vertical) = match (&self.section, &self.joint_orientation) {
            (Some(section), None) => {
                let field = "map.section";
                let at = check.finite(&format!("{field}.at"), section.at, MAX_LENGTH)?;
                let ranges = [(Coordinate::X, section.x), (Coordinate::Y, section.y), (Coordinate::Z, section.z)];
                let range = |coordinate: Coordinate| ranges[coordinate.index()].1;
                if range(section.fixed).is_some() {
                    return Err(check.error(
                        format!("{field}.{}", section.fixed),
                        format!("the section fixes {} = {}; give ranges only for the other two coordinates", section.fixed, show(at)),
                    ));
                }
                let (h, v) = section.fixed.section_axes();
                let axis = |coordinate: Coordinate| {
                    let name = format!("{field}.{coordinate}");
                    let spec = range(coordinate).ok_or_else(|| {
                        check.error(&name, format!("missing: a section with {} fixed needs ranges of {h} and {v}", section.fixed))
                    })?;
                    spec.validate(check, &name, Quantity::Position(coordinate), MAX_LENGTH)
                };
                let (horizontal, vertical) = (axis(h)?, axis(v)?);
                let mut orientation = [0.0; 3];
                for (k, value) in section.orientation.iter().enumerate() {
                    orientation[k] = check.finite(&format!("{field}.orientation[{k}]"), *value, MAX_ANGLE_DEG)?.to_radians();
                }
                let tilt_deg = check.finite(&format!("{field}.tilt"), section.tilt, MAX_ANGLE_DEG)?;
                let tilt = within_tilt(&format!("{field}.tilt"), tilt_deg)?;
                (MapKind::Section { fixed: section.fixed, at, orientation, tilt }, horizontal, vertical)
            }
            (None, Some(joint)) => {
                let field = "map.joint_orientation";
                let mut position = Vector3::zeros();
                for (k, value) in joint.position.iter().enumerate() {
                    position[k] = check.finite(&format!("{field}.position[{k}]"), *value, MAX_LENGTH)?;
                }
                let alpha = check.finite(&format!("{field}.alpha"), joint.alpha, MAX_ANGLE_DEG)?.to_radians();
                let gamma = check.finite(&format!("{field}.gamma"), joint.gamma, MAX_ANGLE_DEG)?.to_radians();
                let beta = joint.beta.validate(check, &format!("{field}.beta"), Quantity::Beta, MAX_ANGLE_DEG)?;
                let tilt = joint.tilt.validate(check, &format!("{field}.tilt"), Quantity::Tilt, MAX_ANGLE_DEG)?;
                within_tilt(&format!("{field}.tilt.min"), tilt.min)?;
                within_tilt(&format!("{field}.tilt.max"), tilt.max)?;
                (MapKind::JointOrientation { position, alpha, gamma }, beta, tilt)
            }
            (Some(_), Some(_)) => {
                return Err(check.error("map.joint_orientation", "give either [map.section] or [map.joint_orientation], not both"));
            }
            (None, None) => {
                return Err(check.error("map.section", "missing: give a [map.section] or a [map.joint_orientation]"));
            }
        };
        let branch = match (self.branch, &self.reference) {
            (BranchSpec::MaxManipulability, None) => BranchRule::MaxManipulability,
            (BranchSpec::MaxManipulability, Some(_)) => {
                return Err(check.error("map.reference", "only used with branch = \"continuous\""));
            }
            (BranchSpec::Continuous, None) => {
                return Err(check.error("map.reference", "missing: branch = \"continuous\" needs a [map.reference]"));
            }
            (BranchSpec::Continuous, Some(reference)) => reference.validate(check, robot, &horizontal, &vertical)?,
        };
        let singular_threshold = self
            .singular_threshold
            .map(|t| check.positive("map.singular_threshold", t, MAX_LENGTH.powi(3)))
            .transpose()?;
        let levels = self.levels.as_ref().map(|levels| validate_levels(check, levels)).transpose()?;
        let family_table_angle = self
            .family_table_angle
            .map(|angle| check.finite("map.family_table_angle", angle, MAX_ANGLE_DEG).map(f64::to_radians))
            .transpose()?;
        Ok(MapDefinition {
            title: self.title.clone(),
            kind,
            horizontal,
            vertical,
            branch,
            family_table_angle,
            singular_threshold,
            levels,
        })
    }
}

impl RangeSpec {
    fn validate(&self, check: Checker<'_>, field: &str, quantity: Quantity, magnitude: f64) -> Result<GridAxis> {
        let min = check.finite(&format!("{field}.min"), self.min, magnitude)?;
        let max = check.finite(&format!("{field}.max"), self.max, magnitude)?;
        if min >= max {
            return Err(check.error(format!("{field}.min"), format!("min {} must be below max {}", show(min), show(max))));
        }
        if !(2..=MAX_POINTS).contains(&self.points) {
            return Err(check.error(format!("{field}.points"), format!("{} points; give 2 to {MAX_POINTS}", self.points)));
        }
        Ok(GridAxis { quantity, min, max, points: self.points })
    }
}

impl ReferenceSpec {
    fn validate(&self, check: Checker<'_>, robot: &Robot, horizontal: &GridAxis, vertical: &GridAxis) -> Result<BranchRule> {
        let mut reference = [0; 2];
        for (k, axis) in [horizontal, vertical].into_iter().enumerate() {
            let field = format!("map.reference.at[{k}]");
            let value = check.finite(&field, self.at[k], MAX_LENGTH)?;
            if value < axis.min || value > axis.max {
                return Err(check.error(
                    field,
                    format!("{} is outside the map's {} range {} to {}", show(value), axis.quantity.name(), show(axis.min), show(axis.max)),
                ));
            }
            reference[k] = axis.nearest_index(value);
        }
        if self.q.len() != robot.dof() {
            return Err(check.error(
                "map.reference.q",
                format!("{} values given, but the robot has {} joints", self.q.len(), robot.dof()),
            ));
        }
        let mut q = JointVector::zeros();
        for (k, (value, joint)) in self.q.iter().zip(&robot.joints).enumerate() {
            let field = format!("map.reference.q[{k}]");
            q[k] = match joint.kind {
                JointKind::Revolute => check.finite(&field, *value, MAX_ANGLE_DEG)?.to_radians(),
                JointKind::Prismatic => check.finite(&field, *value, MAX_LENGTH)?,
            };
        }
        Ok(BranchRule::Continuous { reference, q })
    }
}

fn validate_levels(check: Checker<'_>, levels: &[f64]) -> Result<Vec<f64>> {
    if levels.is_empty() {
        return Err(check.error("map.levels", "give at least one level, or leave it out for automatic levels"));
    }
    for (k, &level) in levels.iter().enumerate() {
        let field = format!("map.levels[{k}]");
        check.positive(&field, level, MAX_LENGTH.powi(3))?;
        if k > 0 && level <= levels[k - 1] {
            return Err(check.error(field, format!("{} must be above the level before it, {}", show(level), show(levels[k - 1]))));
        }
    }
    Ok(levels.to_vec())
}
