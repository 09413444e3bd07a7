//! Inverse kinematics: the tool pose → joint vectors.
//!
//! - [`closed_form`]: every solution of the paper's robot–positioner chain (and of any chain
//!   with the same structure, however it is written: a standard or modified DH table, a URDF,
//!   base and tool offsets, recognised through the standard-DH table equivalent to its joint
//!   axes, [`crate::kinematics::equivalent_dh`]) with the positioner tilt fixed, `q2 = C` (the
//!   paper's §2, Table 3, re-derived), each verified by forward kinematics; the degenerate
//!   case, where the solutions form a one-parameter family, is detected and sampled.
//! - [`numerical`]: damped least squares on the 6-D pose error for any chain, joint limits
//!   respected, from several seeded starts; the cross-check of the closed form.
//! - [`limits`]: joint bounds, and fitting revolute angles into their limits by 2π shifts.
//! - [`choose_solution`]: one solution by a rule (highest manipulability, nearest to a
//!   configuration), within the limits: the IK start rule of problem files.
//! - [`pose_solutions`]: every solution of one pose at a held tilt, as `rp-planner ik` lists
//!   them.
//! - [`start_candidates`]: every distinct solution at a held tilt within the limits, the
//!   candidates of `[start] choose = "best_run"`.
//!
//! Units: angles in rad, lengths in the chain's length unit. A pose's error is measured as the
//! distance between tool points (length unit) and the angle of the rotation vector of
//! `R_reached R_targetᵀ` (rad).

mod candidates;
mod choose;
mod pose_solutions;
pub mod closed_form;
pub mod limits;
pub mod numerical;
// The reach failure is plain data at the bottom of the house, beside the error it fills.
use crate::error::reach;
mod solution;

pub use candidates::{StartCandidate, greedy_start, start_candidates};
pub use choose::{
    NUMERICAL_SEEDS, SolutionChoice, choose_closed_form_solution, choose_solution, choose_solution_with, numerical_solutions_at_tilt,
};
pub(crate) use choose::{choose_numerical_solution, refine_family_sample};
pub use pose_solutions::{IkMethod, PoseSolution, PoseSolutions, pose_solutions};
pub use closed_form::{ClosedForm, FAMILY_SAMPLES, Metrics, TILT_JOINT, closed_form_ik};
pub use limits::{JointBounds, LimitMiss, fit_to_limits};
pub use numerical::{IkStatus, NumericalIkOutcome, NumericalIkSettings, numerical_ik, numerical_ik_solutions};
pub use reach::{OutOfReach, ReachFailure};
pub use solution::{Branch, ElbowBranch, IkSolution, IkSolutions, MAX_REGULAR_SOLUTIONS, TableRoot, WaistBranch};

use std::f64::consts::{PI, TAU};

use crate::kinematics::{Frame, Pose, rotation_vector};

/// Largest position error (length unit) of a returned closed-form solution, checked by forward
/// kinematics.
pub const POSITION_TOLERANCE: f64 = 1e-9;

/// Largest orientation error (rad, angle of the rotation vector) of a returned closed-form
/// solution, checked by forward kinematics.
pub const ORIENTATION_TOLERANCE: f64 = 1e-9;

/// `(position error (length unit), orientation error (rad))` of a reached tool frame against
/// a target pose.
pub fn pose_error(reached: &Frame, target: &Pose) -> (f64, f64) {
    let position = (reached.translation.vector - target.position).norm();
    let orientation = rotation_vector(&(reached.rotation * target.rotation.inverse())).norm();
    (position, orientation)
}

/// `angle` (rad) wrapped into `(−π, π]`.
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle - TAU * (angle / TAU).round();
    if wrapped <= -PI { wrapped + TAU } else { wrapped }
}
