//! The singular states of the paper (eq. 26–28), recognised by the axis geometry they describe.
//!
//! The printed trigonometric conditions are partly garbled, so each state is defined by what the
//! paper says happens to the Jacobian, and the rank that follows was verified numerically
//! (see `tests/singular_states.rs`):
//!
//! | state | geometry | printed condition | rank of the 6×7 J |
//! | --- | --- | --- | --- |
//! | 1 (eq. 26) | waist and wrist-roll axes collinear (3rd and 7th columns equal) | `s456 = 0` and zero reach | 6 (the arm's own 6×5 block drops to rank 4) |
//! | 2 (eq. 27) | table, waist and wrist-roll axes parallel and coplanar | `s2 = s3 = s456 = 0` | 5 |
//! | 3 (eq. 28) | table and wrist-roll axes collinear (1st and 7th columns equal) | `s3 = 0`, `\|s456\| = \|s2\|` | 5 |

use nalgebra::Vector3;

use super::Frames;

/// Axes within this angle (rad) and lines within [`NEAR_DISTANCE_FRACTION`] of the chain's
/// length scale count as *near* a state.
pub const NEAR_ANGLE_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// Fraction of the chain's length scale (sum of |a| and |d|) within which lines count as near.
pub const NEAR_DISTANCE_FRACTION: f64 = 0.05;
/// Angles (rad) and distances (fractions of the length scale) below this count as *at* a state.
const AT_TOLERANCE: f64 = 1e-7;

/// One of the paper's three singular states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperSingularState {
    /// State 1 (eq. 26): the waist and wrist-roll axes are collinear. The arm alone loses a
    /// degree of freedom; with the positioner the system keeps rank 6.
    WaistRollCollinear,
    /// State 2 (eq. 27): the table, waist and wrist-roll axes are parallel and coplanar
    /// (`s2 = s3 = s456 = 0` on the paper's chain). Rank 5.
    ParallelCoplanarAxes,
    /// State 3 (eq. 28): the table and wrist-roll axes are collinear. Rank 5.
    TableRollCollinear,
}

impl PaperSingularState {
    /// The paper's number for the state (1, 2 or 3).
    pub fn number(self) -> u8 {
        match self {
            Self::WaistRollCollinear => 1,
            Self::ParallelCoplanarAxes => 2,
            Self::TableRollCollinear => 3,
        }
    }

    /// One line saying what the state is.
    pub fn description(self) -> &'static str {
        match self {
            Self::WaistRollCollinear => "waist and wrist-roll axes collinear (arm-only singularity)",
            Self::ParallelCoplanarAxes => "table, waist and wrist-roll axes parallel and coplanar",
            Self::TableRollCollinear => "table and wrist-roll axes collinear",
        }
    }
}

/// How close a configuration is to one singular state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SingularStateCheck {
    /// Which state.
    pub state: PaperSingularState,
    /// Largest angle between axes that the state wants parallel (rad, in `[0, π/2]`).
    pub angle_rad: f64,
    /// Largest distance between lines that the state wants collinear or coplanar (length unit).
    pub distance: f64,
    /// Within numerical tolerance of the state.
    pub at: bool,
    /// Within [`NEAR_ANGLE_RAD`] and [`NEAR_DISTANCE_FRACTION`] of the state.
    pub near: bool,
}

/// Checks the three states for a chain whose table (first positioner), waist (first robot) and
/// wrist-roll (last) joints have the given 0-based indices. `length_scale` (length unit) sets
/// what "near" means for distances.
pub fn paper_singular_states(
    frames: &Frames,
    table: usize,
    waist: usize,
    roll: usize,
    length_scale: f64,
) -> [SingularStateCheck; 3] {
    let axis = |j| frames.joint_axis(j);
    let origin = |j| frames.joint_origin(j).coords;
    let check = |state, angle_rad: f64, distance: f64| SingularStateCheck {
        state,
        angle_rad,
        distance,
        at: angle_rad < AT_TOLERANCE && distance < AT_TOLERANCE * length_scale,
        near: angle_rad < NEAR_ANGLE_RAD && distance < NEAR_DISTANCE_FRACTION * length_scale,
    };
    let collinear = |a: usize, b: usize| {
        (axis_angle(&axis(a), &axis(b)), line_distance(&origin(a), &axis(a), &origin(b)))
    };

    let (angle1, distance1) = collinear(waist, roll);
    let (angle3, distance3) = collinear(table, roll);
    let angle2 = axis_angle(&axis(table), &axis(waist)).max(axis_angle(&axis(table), &axis(roll)));
    let distance2 = coplanar_distance(&axis(table), &origin(table), &origin(waist), &origin(roll));
    [
        check(PaperSingularState::WaistRollCollinear, angle1, distance1),
        check(PaperSingularState::ParallelCoplanarAxes, angle2, distance2),
        check(PaperSingularState::TableRollCollinear, angle3, distance3),
    ]
}

/// Angle between two lines' directions, ignoring sense (rad, in `[0, π/2]`).
fn axis_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b).abs())
}

/// Distance of `point` from the line through `origin` along the unit `direction`.
fn line_distance(origin: &Vector3<f64>, direction: &Vector3<f64>, point: &Vector3<f64>) -> f64 {
    (point - origin).cross(direction).norm()
}

/// For three lines parallel to the unit `direction` through `a`, `b`, `c`: how far the nearer of
/// `b`, `c` lies from the plane through the line at `a` and the farther one.
fn coplanar_distance(
    direction: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> f64 {
    let across = |p: &Vector3<f64>| {
        let d = p - a;
        d - direction * direction.dot(&d)
    };
    let (db, dc) = (across(b), across(c));
    let (far, near) = if db.norm() >= dc.norm() { (db, dc) } else { (dc, db) };
    if far.norm() == 0.0 { 0.0 } else { near.cross(&far).norm() / far.norm() }
}
