//! What a control step must achieve: the task error `dX_k` and the task Jacobian.
//!
//! Every controller steps the same way, so that their comparison is fair: with `p_d`, `R_d`
//! the seam pose of the *next* step and `p(q)`, `R(q)` the tool pose now,
//!
//! ```text
//! pose (6-D):        dX = [p_d − p(q); rotvec(R_d R(q)ᵀ)]               J_task = J
//! torch_axis (5-D):  dX = [p_d − p(q); b1·e_z; b2·e_z]                  J_task = [J_v; b1ᵀ J_ω; b2ᵀ J_ω]
//! ```
//!
//! and the task velocity is `v = dX / dt`. For `torch_axis`, `b1`, `b2` are the x and y axes
//! of the current tool frame (perpendicular to the current approach axis `z`), and `e_z` is the
//! rotation vector of the smallest rotation that turns `z` onto the desired approach axis
//! `z_d` (axis `z × z_d`, angle `∠(z, z_d)`). That error ignores the roll about the torch
//! axis exactly; projecting the full `rotvec(R_d Rᵀ)` would not once the free roll has drifted.

use nalgebra::{Vector3, Vector6};

use crate::kinematics::{Configuration, Jacobian, Pose, rotation_vector};

/// Which part of the tool pose a step must achieve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskMode {
    /// Position and full orientation: a 6-D task.
    Pose,
    /// Position and approach (torch) axis; the rotation about the torch axis is free: a 5-D task
    /// with one more degree of redundancy.
    TorchAxis,
}

impl TaskMode {
    /// The task dimension `m` (6 or 5).
    pub fn dimension(self) -> usize {
        match self {
            Self::Pose => 6,
            Self::TorchAxis => 5,
        }
    }
}

/// The task of one step: error and Jacobian, stored 6-D with zero rows beyond the task
/// dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// `dX`: position rows in length unit, angular rows in rad; zero beyond `dimension`.
    pub error: Vector6<f64>,
    /// The task Jacobian (rows as `error`, padded to 6×[`crate::MAX_JOINTS`]).
    pub jacobian: Jacobian,
    /// The task dimension `m` (6 or 5).
    pub dimension: usize,
}

impl Task {
    /// The task of reaching `desired` from `configuration` in one step.
    pub fn new(mode: TaskMode, configuration: &Configuration, desired: &Pose) -> Self {
        let tool = configuration.tool_pose();
        let j = configuration.jacobian();
        let mut error = Vector6::zeros();
        error
            .fixed_rows_mut::<3>(0)
            .copy_from(&(desired.position - tool.position));
        let mut jacobian = *j;
        match mode {
            TaskMode::Pose => {
                let turn = rotation_vector(&(desired.rotation * tool.rotation.inverse()));
                error.fixed_rows_mut::<3>(3).copy_from(&turn);
            }
            TaskMode::TorchAxis => {
                let axes = tool.rotation.matrix();
                let turn = approach_error(&tool.approach(), &desired.approach());
                let angular = j.fixed_rows::<3>(3);
                for (row, axis) in [axes.column(0), axes.column(1)].iter().enumerate() {
                    error[3 + row] = axis.dot(&turn);
                    jacobian
                        .row_mut(3 + row)
                        .copy_from(&(axis.transpose() * angular));
                }
                jacobian.row_mut(5).fill(0.0);
            }
        }
        Self {
            error,
            jacobian,
            dimension: mode.dimension(),
        }
    }
}

/// The rotation vector (rad) of the smallest rotation that turns the unit `approach` onto the
/// unit `desired`; zero when they agree. Antiparallel axes have no unique smallest rotation;
/// then the half turn about any axis perpendicular to `approach` is returned.
pub fn approach_error(approach: &Vector3<f64>, desired: &Vector3<f64>) -> Vector3<f64> {
    let axis = approach.cross(desired);
    let sine = axis.norm();
    let angle = sine.atan2(approach.dot(desired));
    if sine > 1e-300 {
        return axis * (angle / sine);
    }
    if angle < 1.0 {
        return Vector3::zeros();
    }
    let helper = if approach.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    approach.cross(&helper).normalize() * angle
}

/// How far `pose` is from `desired`: position distance (length unit) and orientation error
/// (rad): the full rotation angle for `pose`, the angle between approach axes for
/// `torch_axis`.
pub fn tracking_error(mode: TaskMode, pose: &Pose, desired: &Pose) -> (f64, f64) {
    let position = (desired.position - pose.position).norm();
    let orientation = match mode {
        TaskMode::Pose => rotation_vector(&(desired.rotation * pose.rotation.inverse())).norm(),
        TaskMode::TorchAxis => approach_error(&pose.approach(), &desired.approach()).norm(),
    };
    (position, orientation)
}
