//! Every solution of one tool pose with the positioner tilt held, as `rp-planner ik` lists
//! them: the closed form where the chain has the paper's structure (every branch, or a
//! degenerate family's samples), numerical inverse kinematics otherwise; each with its joints
//! fitted into the limits where a 2π shift allows, its manipulability, σ_min and errors, best
//! (highest w) first.

use super::choose::numerical_solutions_at_tilt;
use super::{ClosedForm, IkSolutions, fit_to_limits};
use crate::error::{Error, Result};
use crate::kinematics::{Configuration, JointVector, Pose};
use crate::robot::Robot;

/// How the solutions were found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IkMethod {
    /// The closed form, every branch checked by forward kinematics.
    ClosedForm,
    /// Numerical inverse kinematics from seeded starts, because the closed form does not apply
    /// (the reason, on one line).
    Numerical(String),
}

/// One solution of the pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSolution {
    /// Joint values (rad / length unit, padded): revolute angles shifted by 2π into the limits
    /// where a shift fits, else as solved.
    pub q: JointVector,
    /// Whether every joint is within its limits.
    pub within_limits: bool,
    /// `sqrt(det(J Jᵀ))` of the whole chain (length³).
    pub manipulability: f64,
    /// Smallest singular value of the whole chain's Jacobian.
    pub sigma_min: f64,
    /// `table±/facing|over/elbow±` (`free` marks a family's parameter), or `numerical`.
    pub branch: String,
    /// Distance of the reached tool point from the pose (length unit).
    pub position_error: f64,
    /// Angle between the reached and the asked orientation (rad).
    pub orientation_error: f64,
}

/// Every solution of a pose at one tilt.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSolutions {
    /// How they were found.
    pub method: IkMethod,
    /// Highest manipulability first.
    pub solutions: Vec<PoseSolution>,
    /// The joint (0-based) that parametrises a degenerate family, whose samples `solutions`
    /// then are.
    pub free_joint: Option<usize>,
    /// Closed-form branches dropped because forward kinematics did not reproduce the pose to
    /// 1e-9 (they occur only at numerically ill-conditioned poses).
    pub rejected: usize,
}

/// Every solution of `pose` (table frame) with the tilt held at `tilt` (rad). Fails with
/// [`Error::Unreachable`] (saying by how much, in the robot's unit) when the closed form finds
/// the pose out of reach, with [`Error::InvalidInput`] when no closed-form branch survives the
/// forward-kinematics check or no numerical start converges (saying how close the best came),
/// and when the robot has no tilt joint to hold.
pub fn pose_solutions(robot: &Robot, pose: &Pose, tilt: f64) -> Result<PoseSolutions> {
    let mut found = match ClosedForm::new(&robot.chain) {
        Ok(solver) => closed_form_solutions(robot, &solver, pose, tilt)?,
        Err(Error::ClosedFormNotApplicable { reason }) => numerical_solutions(robot, pose, tilt, reason)?,
        Err(other) => return Err(other),
    };
    found.solutions.sort_by(|a, b| b.manipulability.total_cmp(&a.manipulability));
    Ok(found)
}

/// `q` fitted into the limits where a 2π shift allows, and whether it is within them.
fn fitted(robot: &Robot, q: &JointVector) -> (JointVector, bool) {
    match fit_to_limits(robot, q, q) {
        Ok(fitted) => (fitted, true),
        Err(_) => (*q, false),
    }
}

fn closed_form_solutions(robot: &Robot, solver: &ClosedForm, pose: &Pose, tilt: f64) -> Result<PoseSolutions> {
    let solutions: IkSolutions = solver.solve(pose, tilt).map_err(|error| match error {
        Error::Unreachable(miss) => Error::Unreachable(miss.with_unit(robot.length_unit)),
        other => other,
    })?;
    if solutions.is_empty() {
        return Err(Error::InvalidInput {
            what: String::from("inverse kinematics"),
            reason: format!(
                "no closed-form branch reproduced the pose to 1e-9 ({} rejected as numerically inaccurate)",
                solutions.rejected()
            ),
        });
    }
    let solutions_found = solutions
        .solutions()
        .iter()
        .map(|solution| {
            let (q, within_limits) = fitted(robot, &solution.q);
            let sigma_min = solution
                .sigma_min
                .unwrap_or_else(|| Configuration::new(&robot.chain, &solution.q).singular_values().smallest());
            PoseSolution {
                q,
                within_limits,
                manipulability: solution.manipulability,
                sigma_min,
                branch: solution.branch.to_string(),
                position_error: solution.position_error,
                orientation_error: solution.orientation_error,
            }
        })
        .collect();
    Ok(PoseSolutions {
        method: IkMethod::ClosedForm,
        solutions: solutions_found,
        free_joint: solutions.free_joint(),
        rejected: solutions.rejected(),
    })
}

fn numerical_solutions(robot: &Robot, pose: &Pose, tilt: f64, because: String) -> Result<PoseSolutions> {
    let solutions = numerical_solutions_at_tilt(robot, pose, tilt, None, true)?
        .iter()
        .map(|outcome| {
            let configuration = Configuration::new(&robot.chain, &outcome.q);
            let (q, within_limits) = fitted(robot, &outcome.q);
            PoseSolution {
                q,
                within_limits,
                manipulability: configuration.manipulability(),
                sigma_min: configuration.singular_values().smallest(),
                branch: String::from("numerical"),
                position_error: outcome.position_error,
                orientation_error: outcome.orientation_error,
            }
        })
        .collect();
    Ok(PoseSolutions { method: IkMethod::Numerical(because), solutions, free_joint: None, rejected: 0 })
}
