//! The paper's scheme (eq. 31–35): `qd = J⁺ v + (I − J⁺J) k ∇w`.
//!
//! The null-space term climbs the manipulability gradient without disturbing the task (to
//! first order). The gain `k ≥ 0` is the largest for which no joint exceeds its rate limit
//! (eq. 35, re-derived: with `a = J⁺ v` and `b = (I − J⁺J)∇w`, `|a_j + k b_j| ≤ v_j` for every
//! `j`), and 0 when `a` alone already exceeds a limit. The scheme knows no position limits: that
//! is the paper's method, and the reports show what it costs.

use super::pinv::pseudo_inverse;
use super::{
    Controller, ControllerKind, StepInput, StepKinematics, StepOutput, StepStatus, task_residual,
};
use crate::kinematics::JointVector;
use crate::task::TaskMode;

/// The largest `k ≥ 0` with `|a_j + k b_j| ≤ limit_j` for every joint `j < dof`, or `None`
/// when `|a_j| > limit_j` for some `j` (no `k` helps). `f64::INFINITY` when `b = 0`.
pub fn largest_gain(
    a: &JointVector,
    b: &JointVector,
    limit: &JointVector,
    dof: usize,
) -> Option<f64> {
    let mut gain = f64::INFINITY;
    for j in 0..dof {
        if a[j].abs() > limit[j] {
            return None;
        }
        if b[j] != 0.0 {
            let room = limit[j] * b[j].signum() - a[j];
            gain = gain.min(room / b[j]);
        }
    }
    Some(gain.max(0.0))
}

/// The gradient-projection controller.
#[derive(Debug, Clone)]
pub struct ProjectionController {
    mode: TaskMode,
    cutoff: f64,
    gain_cap: Option<f64>,
    rate_limit: JointVector,
    dof: usize,
}

impl ProjectionController {
    /// A projection controller for task `mode`: pseudo-inverse `cutoff` (relative), optional
    /// `gain_cap`, per-joint `rate_limit` (rad/s / length unit/s, padded) of `dof` joints.
    pub fn new(
        mode: TaskMode,
        cutoff: f64,
        gain_cap: Option<f64>,
        rate_limit: JointVector,
        dof: usize,
    ) -> Self {
        Self {
            mode,
            cutoff,
            gain_cap,
            rate_limit,
            dof,
        }
    }
}

impl Controller for ProjectionController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Projection
    }

    fn step(&mut self, input: &StepInput<'_>) -> StepOutput {
        let kinematics = StepKinematics::new(self.mode, input);
        let jacobian = &kinematics.task.jacobian;
        let inverse = pseudo_inverse(jacobian, self.cutoff);
        let (_, gradient) = kinematics
            .configuration
            .manipulability_and_gradient(input.chain);
        let task_rate = inverse * kinematics.velocity;
        let null_rate = gradient - inverse * (jacobian * gradient);
        let gain = largest_gain(&task_rate, &null_rate, &self.rate_limit, self.dof);
        let mut status = StepStatus::exact();
        status.task_exceeds_rate_limit = gain.is_none();
        let gain = gain.unwrap_or(0.0);
        let gain = match self.gain_cap {
            Some(cap) => gain.min(cap),
            None if gain.is_finite() => gain,
            // b = 0 (a stationary point of w, or no redundancy): nothing to climb.
            None => 0.0,
        };
        let rate = task_rate + null_rate * gain;
        StepOutput {
            rate,
            status,
            iterations: 0,
            task_residual: task_residual(&kinematics.task, &kinematics.velocity, &rate),
        }
    }
}
