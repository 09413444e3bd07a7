//! Choosing one inverse-kinematics solution of a pose: the rule of a problem's `[start]`
//! section. Closed form where the chain's structure allows, numerical otherwise.

use super::closed_form::{ClosedForm, Metrics};
use super::limits::{JointBounds, LimitMiss, fit_to_limits};
use super::numerical::{NumericalIkOutcome, NumericalIkSettings, numerical_ik, numerical_ik_solutions};
use super::solution::{IkSolution, IkSolutions};
use crate::search::golden_section_min;
use crate::error::{Error, Result};
use crate::kinematics::{Configuration, JointKind, JointVector, Pose};
use crate::robot::Robot;

/// Golden-section steps when refining the free parameter of a degenerate family: they shrink
/// the bracket of two sample spacings (10°) below 1e-10 rad.
const REFINE_STEPS: usize = 56;

/// Which solution to take.
#[derive(Debug, Clone, PartialEq)]
pub enum SolutionChoice {
    /// The one with the highest manipulability.
    MaxManipulability,
    /// The one nearest (Euclidean distance over the joints, rad / length unit) to this joint
    /// vector (padded).
    NearestTo(JointVector),
}

/// Starts of the numerical inverse kinematics when the closed form does not apply (the same
/// number as `rp-planner ik`).
pub const NUMERICAL_SEEDS: usize = 24;

/// The solution of `pose` with the tilt ([`Robot::tilt_joint`]) at `tilt` (rad) that `choice`
/// prefers among those that fit `robot`'s joint limits, revolute angles shifted by multiples of
/// 2π to fit (toward the `NearestTo` target, when given).
///
/// Chains with the structure of the paper's are solved in closed form, see
/// [`choose_closed_form_solution`]. Other chains are solved numerically with the tilt held:
/// [`NUMERICAL_SEEDS`] deterministic starts (and, for `NearestTo`, the target itself first),
/// every distinct converged solution scored by the choice. The solutions of a redundant chain
/// form a family; the starts sample it, so `MaxManipulability` takes the best sample, not the
/// family's maximum. Fails with [`Error::InvalidInput`] when no start converges (saying how
/// close the best came) and [`Error::NoSolutionWithinLimits`] when none fits the limits.
pub fn choose_solution(robot: &Robot, pose: &Pose, tilt: f64, choice: &SolutionChoice) -> Result<JointVector> {
    match ClosedForm::new(&robot.chain) {
        Ok(_) => choose_closed_form_solution(robot, pose, tilt, choice),
        Err(Error::ClosedFormNotApplicable { .. }) => choose_numerical_solution(robot, pose, tilt, choice, true, false),
        Err(other) => Err(other),
    }
}

/// The distinct solutions numerical inverse kinematics finds for `pose` with the robot's tilt
/// joint (its second positioner joint, [`Robot::tilt_joint`]) held at `tilt` (rad), from
/// [`NUMERICAL_SEEDS`] seeded starts, the one from `nearest` (rad / length unit) first when it
/// converges. Fails with [`Error::InvalidInput`] when the robot has no tilt joint, and when no
/// start converges: saying how close the best start came when `explain_miss` (which costs
/// another round of starts), and only that none converged otherwise.
pub fn numerical_solutions_at_tilt(
    robot: &Robot,
    pose: &Pose,
    tilt: f64,
    nearest: Option<&JointVector>,
    explain_miss: bool,
) -> Result<Vec<NumericalIkOutcome>> {
    let tilt_joint = robot.tilt_joint().ok_or_else(|| Error::InvalidInput {
        what: String::from("inverse kinematics"),
        reason: format!("the robot `{}` has no second positioner joint to hold at the tilt", robot.name.escape_debug()),
    })?;
    let bounds = JointBounds::from_robot(robot).with_fixed(tilt_joint, tilt);
    let settings = NumericalIkSettings { seeds: NUMERICAL_SEEDS, ..NumericalIkSettings::default() };
    let mut found = numerical_ik_solutions(&robot.chain, &bounds, pose, &settings);
    if let Some(target) = nearest {
        let from_target = numerical_ik(&robot.chain, &bounds, pose, Some(target), &NumericalIkSettings { seeds: 1, ..settings });
        if from_target.converged() {
            found.insert(0, from_target);
        }
    }
    if found.is_empty() && !explain_miss {
        return Err(Error::InvalidInput {
            what: String::from("inverse kinematics"),
            reason: format!("no numerical start of {} converged", settings.seeds),
        });
    }
    if found.is_empty() {
        let best = numerical_ik(&robot.chain, &bounds, pose, None, &settings);
        return Err(Error::InvalidInput {
            what: String::from("inverse kinematics"),
            reason: format!(
                "pose out of reach (numerical inverse kinematics, {} starts): the closest configuration misses by {:.4} {} and {:.4} deg",
                settings.seeds,
                best.position_error,
                robot.length_unit,
                best.orientation_error.to_degrees()
            ),
        });
    }
    Ok(found)
}

/// The numerical branch of [`choose_solution`]. When no start converges it fails with
/// [`Error::InvalidInput`], saying how close the best start came when `explain_miss` (which
/// costs another round of starts) and only that none converged otherwise. With `climb`, under
/// [`SolutionChoice::MaxManipulability`] every solution found is first moved to the local
/// maximum of `w` along its self-motion ([`climb_manipulability`]).
pub(crate) fn choose_numerical_solution(
    robot: &Robot,
    pose: &Pose,
    tilt: f64,
    choice: &SolutionChoice,
    explain_miss: bool,
    climb: bool,
) -> Result<JointVector> {
    let nearest = match choice {
        SolutionChoice::NearestTo(target) => Some(target),
        SolutionChoice::MaxManipulability => None,
    };
    let found = numerical_solutions_at_tilt(robot, pose, tilt, nearest, explain_miss)?;
    let judge = Judge { robot, choice };
    let mut best: Option<(f64, JointVector)> = None;
    let mut closest_miss: Option<LimitMiss> = None;
    for outcome in &found {
        let manipulability = Configuration::new(&robot.chain, &outcome.q).manipulability();
        let scored = judge.score_q(&outcome.q, manipulability).map(|(score, q)| match choice {
            SolutionChoice::MaxManipulability if climb => {
                let (w, q) = climb_manipulability(robot, pose, tilt, q);
                (-w, q)
            }
            _ => (score, q),
        });
        match scored {
            Ok((score, q)) if best.is_none_or(|(b, _)| score < b) => best = Some((score, q)),
            Ok(_) => {}
            Err(miss) if closest_miss.is_none_or(|c| miss.excess < c.excess) => closest_miss = Some(miss),
            Err(_) => {}
        }
    }
    match (best, closest_miss) {
        (Some((_, q)), _) => Ok(q),
        (None, miss) => Err(limit_error(robot, found.len(), miss, 0)),
    }
}

/// The closed-form solution of `pose` at `tilt` (rad) that `choice` prefers among those that
/// fit `robot`'s joint limits, revolute angles shifted by multiples of 2π to fit (toward the
/// `NearestTo` target, when given).
///
/// For a degenerate pose the samples of the family are compared and, for a family in the table
/// angle, the best one's table angle is then refined by golden-section search between its
/// neighbouring samples (a family in the waist angle is only sampled).
///
/// Fails with [`Error::ClosedFormNotApplicable`] for a chain of another structure,
/// [`Error::Unreachable`] (in the robot's unit) when the pose is out of reach, and
/// [`Error::NoSolutionWithinLimits`] when no solution fits the limits.
pub fn choose_closed_form_solution(robot: &Robot, pose: &Pose, tilt: f64, choice: &SolutionChoice) -> Result<JointVector> {
    let solver = ClosedForm::new(&robot.chain)?.with_metrics(Metrics::Manipulability);
    choose_solution_with(&solver, &mut IkSolutions::new(), robot, pose, tilt, choice)
}

/// As [`choose_solution`], with a solver built once for `robot.chain` and a solutions buffer
/// reused across calls, for bulk use: a regular pose then allocates nothing. Afterwards
/// `solutions` holds every solution of the pose ([`IkSolutions::is_degenerate`] says whether
/// they form a family).
pub fn choose_solution_with(
    solver: &ClosedForm,
    solutions: &mut IkSolutions,
    robot: &Robot,
    pose: &Pose,
    tilt: f64,
    choice: &SolutionChoice,
) -> Result<JointVector> {
    solver.solve_into(pose, tilt, solutions).map_err(|error| match error {
        Error::Unreachable(miss) => Error::Unreachable(miss.with_unit(robot.length_unit)),
        other => other,
    })?;
    let solutions = &*solutions;
    let judge = Judge { robot, choice };
    let mut closest_miss: Option<LimitMiss> = None;
    let mut best: Option<(f64, JointVector, &IkSolution)> = None;
    for solution in solutions.solutions() {
        match judge.score(solution) {
            Ok((score, q)) => {
                if best.is_none_or(|(b, _, _)| score < b) {
                    best = Some((score, q, solution));
                }
            }
            Err(miss) => {
                if closest_miss.is_none_or(|c| miss.excess < c.excess) {
                    closest_miss = Some(miss);
                }
            }
        }
    }
    let Some((score, q, solution)) = best else {
        return Err(limit_error(robot, solutions.solutions().len(), closest_miss, solutions.rejected()));
    };
    if solutions.free_joint() != Some(0) {
        return Ok(q);
    }
    let refined = judge.refine_table_angle(solver, pose, tilt, solution);
    Ok(match refined {
        Some((refined_score, refined_q)) if refined_score < score => refined_q,
        _ => q,
    })
}

/// `sample`, one sample of a family in the table angle, with its table angle moved to where
/// the manipulability is highest within one sample spacing either side (golden-section search
/// along its waist and elbow branch, as [`choose_solution`] refines its pick), fitted into the
/// limits; `None` when no point of the bracket fits them. Returns `(manipulability
/// (length³), q)`.
pub(crate) fn refine_family_sample(
    solver: &ClosedForm,
    robot: &Robot,
    pose: &Pose,
    tilt: f64,
    sample: &IkSolution,
) -> Option<(f64, JointVector)> {
    let judge = Judge { robot, choice: &SolutionChoice::MaxManipulability };
    judge.refine_table_angle(solver, pose, tilt, sample).map(|(score, q)| (-score, q))
}

/// Scores solutions by the choice; lower is better.
struct Judge<'a> {
    robot: &'a Robot,
    choice: &'a SolutionChoice,
}

impl Judge<'_> {
    /// The score of `solution` fitted into the limits, or how it misses them.
    fn score(&self, solution: &IkSolution) -> Result<(f64, JointVector), LimitMiss> {
        self.score_q(&solution.q, solution.manipulability)
    }

    /// The score of joint vector `q` whose manipulability is `manipulability`.
    fn score_q(&self, q: &JointVector, manipulability: f64) -> Result<(f64, JointVector), LimitMiss> {
        let n = self.robot.dof();
        match self.choice {
            SolutionChoice::MaxManipulability => {
                let q = fit_to_limits(self.robot, q, q)?;
                Ok((-manipulability, q))
            }
            SolutionChoice::NearestTo(target) => {
                let q = fit_to_limits(self.robot, q, target)?;
                let distance = (q - target).rows(0, n).norm();
                Ok((distance, q))
            }
        }
    }

    /// Golden-section search of the table angle within one sample spacing either side of
    /// `start`, following `start`'s waist and elbow branch.
    fn refine_table_angle(&self, solver: &ClosedForm, pose: &Pose, tilt: f64, start: &IkSolution) -> Option<(f64, JointVector)> {
        let spacing = std::f64::consts::TAU / super::FAMILY_SAMPLES as f64;
        let mut buffer = IkSolutions::new();
        let mut evaluate = |q1: f64| -> Option<(f64, JointVector)> {
            solver.solve_with_table_angle(pose, tilt, q1, &mut buffer).ok()?;
            let solution = buffer.solutions().iter().find(|s| {
                s.branch.waist == start.branch.waist && s.branch.elbow == start.branch.elbow
            })?;
            self.score(solution).ok()
        };
        let value = |result: &Option<(f64, JointVector)>| result.as_ref().map_or(f64::INFINITY, |r| r.0);
        golden_section_min((start.q[0] - spacing, start.q[0] + spacing), REFINE_STEPS, &mut evaluate, value)
    }
}

/// [`Error::NoSolutionWithinLimits`] for `count` solutions, the closest of which misses as
/// `miss` says (none: every one of `rejected` branches failed the forward-kinematics check).
fn limit_error(robot: &Robot, count: usize, miss: Option<LimitMiss>, rejected: usize) -> Error {
    let Some(miss) = miss else {
        return Error::InvalidInput {
            what: String::from("inverse kinematics"),
            reason: format!("no branch passed the forward-kinematics check ({rejected} rejected as inaccurate)"),
        };
    };
    let joint = &robot.joints[miss.joint];
    let amount = match joint.kind {
        JointKind::Revolute => format!("{:.3} deg", miss.excess.to_degrees()),
        JointKind::Prismatic => format!("{:.4} {}", miss.excess, robot.length_unit),
    };
    Error::NoSolutionWithinLimits {
        solutions: count,
        closest: format!("the limits of `{}` by {amount}", joint.name.escape_debug()),
    }
}

/// Largest number of accepted or rejected steps of [`climb_manipulability`].
const CLIMB_STEPS: usize = 80;

/// `q` (a solution of `pose` with the tilt at `tilt`, within the limits) moved along the
/// chain's self-motion at that pose to where the manipulability is locally highest: for a
/// redundant chain solved numerically, whose starts only sample the family of solutions.
///
/// Steepest ascent of `w` projected onto the null space of the Jacobian (tilt column removed),
/// each step pulled back onto the pose by the numerical inverse kinematics started there and
/// kept only when it converges, stays within the limits and raises `w`; the step length
/// (rad / length unit) adapts, from 0.05 down to 1e-7. Returns `(w (length³), q)`; `q` itself
/// when the chain has no self-motion there.
pub(crate) fn climb_manipulability(robot: &Robot, pose: &Pose, tilt: f64, q: JointVector) -> (f64, JointVector) {
    let chain = &robot.chain;
    let Some(tilt_joint) = robot.tilt_joint() else {
        return (Configuration::new(chain, &q).manipulability(), q);
    };
    let bounds = JointBounds::from_robot(robot).with_fixed(tilt_joint, tilt);
    let settings = NumericalIkSettings { seeds: 1, max_iterations: 30, ..NumericalIkSettings::default() };
    let n = robot.dof();
    let (mut q, mut step) = (q, 0.05);
    let mut configuration = Configuration::new(chain, &q);
    let (mut w, mut gradient) = configuration.manipulability_and_gradient(chain);
    for _ in 0..CLIMB_STEPS {
        if step < 1e-7 {
            break;
        }
        let mut jacobian = *configuration.jacobian();
        jacobian.column_mut(tilt_joint).fill(0.0);
        gradient[tilt_joint] = 0.0;
        let gram: nalgebra::Matrix6<f64> = jacobian * jacobian.transpose();
        // (An inverse, not a Cholesky factor: a third call site of nalgebra's 6×6 Cholesky
        // changes how the compiler inlines the one in the manipulability, a hot path.)
        let Some(inverse) = gram.try_inverse() else { break };
        let along = gradient - jacobian.transpose() * (inverse * (jacobian * gradient));
        let norm = along.rows(0, n).norm();
        // (A NaN norm stops too.)
        if norm.is_nan() || norm <= 1e-12 * (1.0 + gradient.rows(0, n).norm()) {
            break;
        }
        let trial = q + along * (step / norm);
        let pulled = numerical_ik(chain, &bounds, pose, Some(&trial), &settings);
        let next = pulled.converged().then(|| Configuration::new(chain, &pulled.q));
        match next {
            Some(next) if next.manipulability() > w => {
                q = pulled.q;
                (w, gradient) = next.manipulability_and_gradient(chain);
                configuration = next;
                step = (step * 2.0).min(0.5);
            }
            _ => step /= 4.0,
        }
    }
    (w, q)
}
