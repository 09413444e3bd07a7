//! The plain pseudo-inverse controller, `qd = J⁺ v` (the paper's eq. 31 with `dP = 0`).
//!
//! It tracks the seam exactly as long as `J` has full rank and knows no limits; near a
//! singularity `J⁺` grows without bound, which is what the paper's example 1 shows.

use nalgebra::SMatrix;

use super::{
    Controller, ControllerKind, StepInput, StepKinematics, StepOutput, StepStatus, task_residual,
};
use crate::kinematics::{Jacobian, MAX_JOINTS};
use crate::task::TaskMode;

/// `J⁺`, n×6 padded to [`MAX_JOINTS`]×6.
pub type PseudoInverse = SMatrix<f64, MAX_JOINTS, 6>;

/// The Moore–Penrose pseudo-inverse of the padded task Jacobian from its (fixed-size,
/// allocation-free) SVD: singular values at or below `relative_cutoff · σ_max` count as zero,
/// which also removes the zero rows of a 5-D task and the zero columns of the padding.
pub fn pseudo_inverse(j: &Jacobian, relative_cutoff: f64) -> PseudoInverse {
    let svd = j.svd(true, true);
    let largest = svd.singular_values.max();
    let threshold = (relative_cutoff * largest).max(f64::MIN_POSITIVE);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        unreachable!("SVD was asked for both U and Vᵀ");
    };
    let mut inverse = PseudoInverse::zeros();
    for (k, &sigma) in svd.singular_values.iter().enumerate() {
        if sigma > threshold {
            inverse += v_t.row(k).transpose() * (u.column(k).transpose() / sigma);
        }
    }
    inverse
}

/// `qd = J⁺ v`.
#[derive(Debug, Clone)]
pub struct PinvController {
    mode: TaskMode,
    cutoff: f64,
}

impl PinvController {
    /// A pseudo-inverse controller for task `mode` with the relative singular-value `cutoff`.
    pub fn new(mode: TaskMode, cutoff: f64) -> Self {
        Self { mode, cutoff }
    }
}

impl Controller for PinvController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Pinv
    }

    fn step(&mut self, input: &StepInput<'_>) -> StepOutput {
        let kinematics = StepKinematics::new(self.mode, input);
        let rate = pseudo_inverse(&kinematics.task.jacobian, self.cutoff) * kinematics.velocity;
        StepOutput {
            rate,
            status: StepStatus::exact(),
            iterations: 0,
            task_residual: task_residual(&kinematics.task, &kinematics.velocity, &rate),
        }
    }
}
