//! What a manipulability map covers: its grid, the fixed degrees of freedom and the branch rule.

use std::fmt;

use nalgebra::Vector3;

use crate::kinematics::{JointVector, Pose};

/// A coordinate of the table (reference) frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Coordinate {
    /// X of the table frame.
    X,
    /// Y of the table frame.
    Y,
    /// Z of the table frame (up from the table at tilt 0).
    Z,
}

impl Coordinate {
    /// `0`, `1`, `2` for X, Y, Z.
    pub fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
        }
    }

    /// The two coordinates of the section where this one is fixed, as (horizontal, vertical) of
    /// the plot: X–Y for a fixed Z, X–Z for a fixed Y, Y–Z for a fixed X.
    pub fn section_axes(self) -> (Self, Self) {
        match self {
            Self::X => (Self::Y, Self::Z),
            Self::Y => (Self::X, Self::Z),
            Self::Z => (Self::X, Self::Y),
        }
    }
}

impl fmt::Display for Coordinate {
    /// `x`, `y` or `z`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::X => "x",
            Self::Y => "y",
            Self::Z => "z",
        })
    }
}

/// The quantity along one axis of a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A position coordinate of the tool point (length unit).
    Position(Coordinate),
    /// The tool's Euler angle β of `R = Rz(α) Ry(β) Rx(γ)` (deg).
    Beta,
    /// The positioner tilt, joint 2 (deg).
    Tilt,
}

impl Quantity {
    /// The name in files and CSV headers: `x`, `y`, `z`, `beta`, `tilt`.
    pub fn name(self) -> String {
        match self {
            Self::Position(c) => c.to_string(),
            Self::Beta => String::from("beta"),
            Self::Tilt => String::from("tilt"),
        }
    }

    /// Whether values are angles in degrees (otherwise lengths in the robot's unit).
    pub fn is_angle(self) -> bool {
        !matches!(self, Self::Position(_))
    }
}

/// One axis of a map grid: `points` values evenly spaced from `min` to `max`, both included,
/// in the axis's unit (length unit for positions, deg for angles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridAxis {
    /// What varies along the axis.
    pub quantity: Quantity,
    /// First value (length unit / deg).
    pub min: f64,
    /// Last value (length unit / deg), above `min`.
    pub max: f64,
    /// Number of grid values, at least 2.
    pub points: usize,
}

impl GridAxis {
    /// Distance between neighbouring grid values (length unit / deg).
    pub fn step(&self) -> f64 {
        (self.max - self.min) / (self.points - 1) as f64
    }

    /// The `i`-th value (length unit / deg); the last one is `max` exactly.
    pub fn value(&self, i: usize) -> f64 {
        if i + 1 == self.points { self.max } else { self.min + i as f64 * self.step() }
    }

    /// The index of the grid value nearest to `value`.
    pub fn nearest_index(&self, value: f64) -> usize {
        let index = ((value - self.min) / self.step()).round();
        index.clamp(0.0, (self.points - 1) as f64) as usize
    }
}

/// The degrees of freedom a map holds fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MapKind {
    /// A section of the work space: the plane `fixed = at` (length unit), the tool orientation
    /// and the tilt fixed; the axes are the two other coordinates.
    Section {
        /// The coordinate held fixed.
        fixed: Coordinate,
        /// Its value (length unit).
        at: f64,
        /// Tool orientation `[α, β, γ]` (rad), `R = Rz(α) Ry(β) Rx(γ)` in the table frame.
        orientation: [f64; 3],
        /// Positioner tilt (rad).
        tilt: f64,
    },
    /// The paper's Fig. 9: the tool point and the Euler angles α and γ fixed; the axes are
    /// the tool angle β (horizontal) and the tilt (vertical).
    JointOrientation {
        /// Tool point (length unit), in the table frame.
        position: Vector3<f64>,
        /// α (rad).
        alpha: f64,
        /// γ (rad).
        gamma: f64,
    },
}

/// Which inverse-kinematics solution a grid point reports.
#[derive(Debug, Clone, PartialEq)]
pub enum BranchRule {
    /// The solution of highest manipulability, over every branch (and over the samples of a
    /// degenerate family, refined).
    MaxManipulability,
    /// The branch continuous with a reference configuration: the reference grid point takes
    /// the solution nearest to `q`, and the grid is walked outward from it — along the
    /// reference row, then up and down each column — each point taking the solution nearest
    /// to the last point solved before it on that walk.
    Continuous {
        /// Grid indices `[horizontal, vertical]` of the reference point.
        reference: [usize; 2],
        /// The reference configuration (rad / length unit, padded).
        q: JointVector,
    },
}

/// A validated map: title, grid, fixed degrees of freedom, branch rule and plot settings.
#[derive(Debug, Clone, PartialEq)]
pub struct MapDefinition {
    /// Title of the plot, naming the case.
    pub title: String,
    /// What is held fixed.
    pub kind: MapKind,
    /// The plot's horizontal axis.
    pub horizontal: GridAxis,
    /// The plot's vertical axis.
    pub vertical: GridAxis,
    /// Which solution each point reports.
    pub branch: BranchRule,
    /// Where the fixed-tilt solutions form a family in the table angle, take its members at
    /// this table angle (rad) instead of searching the whole family; the branch rule then
    /// chooses among them. `None`: the whole family.
    pub family_table_angle: Option<f64>,
    /// Manipulability (length³) below which a point counts as singular; when `None`,
    /// [`DEFAULT_SINGULAR_FRACTION`] of the cube of the robot's length scale.
    pub singular_threshold: Option<f64>,
    /// Iso-lines to draw (length³, increasing); when `None`, round values chosen from the data.
    pub levels: Option<Vec<f64>>,
}

/// When the map file gives no threshold, a point counts as singular when its manipulability is
/// below this fraction of `L³`, `L` the robot's length scale ([`crate::Robot::length_scale`]):
/// 8.8 in³ for the paper's system, whose maps reach 1000–2000 in³. A fixed share of the
/// robot's scale, not of the map's own maximum, so that maps of one robot compare, and a map
/// that is singular everywhere shows as singular everywhere.
pub const DEFAULT_SINGULAR_FRACTION: f64 = 1e-4;

impl MapDefinition {
    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.horizontal.points * self.vertical.points
    }

    /// Whether the grid is empty (never, for a validated map).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The tool pose and the tilt (rad) at grid point `[i, j]` (horizontal, vertical index).
    pub fn target(&self, [i, j]: [usize; 2]) -> (Pose, f64) {
        let (u, v) = (self.horizontal.value(i), self.vertical.value(j));
        match self.kind {
            MapKind::Section { fixed, at, orientation: [alpha, beta, gamma], tilt } => {
                let mut position = Vector3::zeros();
                position[fixed.index()] = at;
                let (h, w) = fixed.section_axes();
                position[h.index()] = u;
                position[w.index()] = v;
                (Pose::from_position_euler(position, alpha, beta, gamma), tilt)
            }
            MapKind::JointOrientation { position, alpha, gamma } => {
                (Pose::from_position_euler(position, alpha, u.to_radians(), gamma), v.to_radians())
            }
        }
    }
}
