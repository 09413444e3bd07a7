//! The `[seam]` section: the path the tool must follow.

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::kinematics::Pose;
use crate::robot::Robot;
use crate::seam::{Seam, SeamDefect, TaskMode, TrackingBounds};

/// Largest |coordinate| of a seam point (length unit).
const MAX_COORDINATE: f64 = 1e6;
/// Largest |Euler angle| of a seam point (deg).
const MAX_ANGLE_DEG: f64 = 3600.0;
/// Most control steps a run may take: the trajectory is held in memory, about 250 bytes a
/// step, and smoothed after.
const MAX_STEPS: usize = 1_000_000;
/// Default `max_position_error`, as a fraction of the robot's length scale (sum of |a| and
/// |d|): 0.45 in for the paper's robot, some thousand times what the controllers leave on its
/// examples, so only a seam the robot cannot follow trips it.
const DEFAULT_POSITION_BOUND_FRACTION: f64 = 0.01;
/// Default `max_orientation_error_deg` (deg).
const DEFAULT_ORIENTATION_BOUND_DEG: f64 = 5.0;

/// `[seam]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeamSpec {
    /// Waypoints `[x, y, z, alpha, beta, gamma]`: tool point (length unit) and ZYX Euler
    /// angles (deg), `R = Rz(alpha) Ry(beta) Rx(gamma)`, in the base (table) frame.
    pub points: Vec<[f64; 6]>,
    /// Travel speed along the position polyline (length unit/s).
    pub speed: f64,
    /// Control period (s).
    pub dt: f64,
    /// `pose` (6-D, default) or `torch_axis` (5-D: rotation about the torch axis free).
    #[serde(default = "pose_task")]
    pub task: TaskMode,
    /// A run fails when the tool point is farther than this from its seam position at any
    /// step (length unit); default 1 % of the robot's length scale (sum of |a| and |d|).
    pub max_position_error: Option<f64>,
    /// A run fails when the orientation error exceeds this at any step (deg); default 5.
    pub max_orientation_error_deg: Option<f64>,
}

fn pose_task() -> TaskMode {
    TaskMode::Pose
}

impl SeamSpec {
    /// Validates the section for `robot` and converts the angles to rad.
    pub(crate) fn validate(&self, check: Checker<'_>, robot: &Robot) -> Result<Seam> {
        let mut poses = Vec::with_capacity(self.points.len());
        for (i, point) in self.points.iter().enumerate() {
            let field = format!("seam.points[{i}]");
            for (c, &value) in point.iter().enumerate() {
                let magnitude = if c < 3 { MAX_COORDINATE } else { MAX_ANGLE_DEG };
                check.finite(&format!("{field}[{c}]"), value, magnitude)?;
            }
            let [x, y, z, alpha, beta, gamma] = *point;
            check_reach(check, robot, &field, nalgebra::Vector3::new(x, y, z))?;
            poses.push(Pose::from_position_euler(
                nalgebra::Vector3::new(x, y, z),
                alpha.to_radians(),
                beta.to_radians(),
                gamma.to_radians(),
            ));
        }
        let speed = check.positive("seam.speed", self.speed, MAX_COORDINATE)?;
        let dt = check.positive("seam.dt", self.dt, 60.0)?;
        let seam = Seam::new(&poses, speed, dt, self.task).map_err(|defect| match defect {
            SeamDefect::TooFewPoints => check.error("seam.points", "give at least two points"),
            SeamDefect::ZeroLengthSegment(i) => check.error(
                format!("seam.points[{i}]"),
                format!(
                    "same position as seam.points[{}]: segments must have a length",
                    i - 1
                ),
            ),
            SeamDefect::RotationTooLarge(i, angle) => check.error(
                format!("seam.points[{i}]"),
                format!(
                    "turned {:.3} deg against the previous point; at most {:.0} deg per segment",
                    angle.to_degrees(),
                    crate::seam::MAX_SEGMENT_ROTATION_RAD.to_degrees()
                ),
            ),
        })?;
        let steps = seam.length() / speed / dt;
        if steps > MAX_STEPS as f64 {
            return Err(check.error(
                "seam.dt",
                format!("the seam takes {steps:.0} steps of dt; at most {MAX_STEPS} are supported"),
            ));
        }
        Ok(seam.with_bounds(self.bounds(check, robot)?))
    }

    fn bounds(&self, check: Checker<'_>, robot: &Robot) -> Result<TrackingBounds> {
        let position = match self.max_position_error {
            Some(value) => check.positive("seam.max_position_error", value, MAX_COORDINATE)?,
            None => DEFAULT_POSITION_BOUND_FRACTION * robot.length_scale(),
        };
        let orientation = match self.max_orientation_error_deg {
            Some(value) => check.positive("seam.max_orientation_error_deg", value, 180.0)?,
            None => DEFAULT_ORIENTATION_BOUND_DEG,
        };
        Ok(TrackingBounds { position, orientation: orientation.to_radians() })
    }
}

/// A seam point beyond [`Robot::reach`] is out of reach whatever the configuration; the
/// position polyline is farthest from the origin at a waypoint, so checking the waypoints
/// checks the whole seam.
fn check_reach(check: Checker<'_>, robot: &Robot, field: &str, position: nalgebra::Vector3<f64>) -> Result<()> {
    let reach = robot.reach();
    let distance = position.norm();
    if distance > reach {
        let unit = robot.length_unit.symbol();
        return Err(check.error(
            field,
            format!(
                "out of reach: {distance:.4} {unit} from the base origin, {:.4} {unit} beyond the {reach:.4} {unit} that the chain can reach at most (the sum of its link lengths)",
                distance - reach
            ),
        ));
    }
    Ok(())
}
