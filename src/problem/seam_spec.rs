//! The `[seam]` section: the path the tool must follow.

use serde::Deserialize;

use super::parse::Checker;
use crate::error::Result;
use crate::kinematics::Pose;
use crate::seam::{Seam, SeamDefect, TaskMode};

/// Largest |coordinate| of a seam point (length unit).
const MAX_COORDINATE: f64 = 1e6;
/// Largest |Euler angle| of a seam point (deg).
const MAX_ANGLE_DEG: f64 = 3600.0;
/// Most control steps a run may take (the trajectory is held in memory).
const MAX_STEPS: usize = 10_000_000;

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
}

fn pose_task() -> TaskMode {
    TaskMode::Pose
}

impl SeamSpec {
    /// Validates the section and converts the angles to rad.
    pub(crate) fn validate(&self, check: Checker<'_>) -> Result<Seam> {
        let mut poses = Vec::with_capacity(self.points.len());
        for (i, point) in self.points.iter().enumerate() {
            let field = format!("seam.points[{i}]");
            for (c, &value) in point.iter().enumerate() {
                let magnitude = if c < 3 { MAX_COORDINATE } else { MAX_ANGLE_DEG };
                check.finite(&format!("{field}[{c}]"), value, magnitude)?;
            }
            let [x, y, z, alpha, beta, gamma] = *point;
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
        Ok(seam)
    }
}
