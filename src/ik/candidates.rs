//! The candidate starts of a seam: every solution of its first pose with the positioner's tilt
//! joint held, within the joint limits, best manipulability first, without duplicates.
//!
//! - a regular pose of a chain with the paper's structure: every closed-form branch (up to 8);
//! - a degenerate pose (a one-parameter family): every sample of the family (every 5° of the free
//!   angle, per waist and elbow branch); a sample that is a local maximum of the manipulability
//!   along its branch of a family in the table angle is refined to that maximum as
//!   `max_manipulability` refines its pick (golden section within one sample spacing);
//! - any other chain: the distinct solutions numerical inverse kinematics finds from
//!   [`NUMERICAL_SEEDS`] seeded starts.
//!
//! The first candidate is the greedy one: the start `choose = "max_manipulability"` takes (for a
//! numerical chain, the solution with the highest manipulability). `[start] choose = "best_run"`
//! ([`crate::start_rule`]) plans the seam from each.

use super::choose::numerical_solutions_at_tilt;
use super::{ClosedForm, FAMILY_SAMPLES, IkSolution, IkSolutions, Metrics, fit_to_limits, refine_family_sample, wrap_angle};
use crate::error::{Error, Result};
use crate::kinematics::{Configuration, JointKind, JointVector, Pose};
use crate::robot::Robot;

/// Two candidates are the same start when every joint agrees to this (rad / length unit,
/// revolute angles modulo 2π).
const SAME_START: f64 = 1e-6;

/// One candidate start configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct StartCandidate {
    /// Its branch (`table-/over/elbow+`), with the free angle for a family sample
    /// (`table-free/facing/elbow+ q1 = 120.000 deg`), or `numerical #i`.
    pub label: String,
    /// The joint vector (rad / length unit, padded), within the joint limits.
    pub q: JointVector,
    /// Its manipulability `sqrt(det(J Jᵀ))` (length³).
    pub manipulability: f64,
}

/// Every candidate start of `pose` with the robot's tilt joint held at `tilt` (rad), within the
/// joint limits, the greedy one first, then highest manipulability first, duplicates dropped
/// (see the module docs).
///
/// Fails with [`Error::Unreachable`] when the pose is out of reach, with
/// [`Error::NoSolutionWithinLimits`] when no solution fits the limits, and with
/// [`Error::InvalidInput`] when numerical inverse kinematics finds no solution.
pub fn start_candidates(robot: &Robot, pose: &Pose, tilt: f64) -> Result<Vec<StartCandidate>> {
    let (mut candidates, greedy) = match ClosedForm::new(&robot.chain) {
        Ok(solver) => closed_form_candidates(&solver.with_metrics(Metrics::Manipulability), robot, pose, tilt)?,
        Err(_) => (numerical_candidates(robot, pose, tilt)?, None),
    };
    // Stable: equal manipulabilities keep the solver's order.
    candidates.sort_by(|a, b| b.manipulability.total_cmp(&a.manipulability));
    // The greedy start first: on a family two refined maxima may have equal w to rounding.
    if let Some(greedy) = greedy
        && let Some(i) = candidates.iter().position(|c| c.q == greedy)
    {
        candidates[..=i].rotate_right(1);
    }
    let mut distinct: Vec<StartCandidate> = Vec::with_capacity(candidates.len());
    for candidate in candidates {
        if !distinct.iter().any(|kept| same_start(robot, &kept.q, &candidate.q)) {
            distinct.push(candidate);
        }
    }
    Ok(distinct)
}

/// The greedy candidate: what `max_manipulability` takes (for a numerical chain, the solution
/// with the highest manipulability).
pub fn greedy_start(robot: &Robot, pose: &Pose, tilt: f64) -> Result<JointVector> {
    let candidates = start_candidates(robot, pose, tilt)?;
    // `start_candidates` fails rather than return no candidate.
    candidates.first().map(|c| c.q).ok_or_else(|| Error::InvalidInput {
        what: String::from("inverse kinematics"),
        reason: String::from("no solution"),
    })
}

/// Every closed-form candidate, and the start `max_manipulability` takes (one of them).
fn closed_form_candidates(
    solver: &ClosedForm,
    robot: &Robot,
    pose: &Pose,
    tilt: f64,
) -> Result<(Vec<StartCandidate>, Option<JointVector>)> {
    let mut solutions = IkSolutions::new();
    // The same errors, in the same words, as `max_manipulability`: its choice is a candidate.
    let greedy = super::choose_solution_with(
        solver,
        &mut solutions,
        robot,
        pose,
        tilt,
        &super::SolutionChoice::MaxManipulability,
    )?;
    let fitted: Vec<(&IkSolution, JointVector)> = solutions
        .solutions()
        .iter()
        .filter_map(|s| fit_to_limits(robot, &s.q, &s.q).ok().map(|q| (s, q)))
        .collect();
    let free_joint = solutions.free_joint();
    let spacing = std::f64::consts::TAU / FAMILY_SAMPLES as f64;
    let candidates = fitted
        .iter()
        .map(|&(solution, q)| {
            let Some(joint) = free_joint else {
                return StartCandidate { label: solution.branch.to_string(), q, manipulability: solution.manipulability };
            };
            let label = format!("{} q{} = {:.3} deg", solution.branch, joint + 1, q[joint].to_degrees());
            let local_maximum = fitted.iter().all(|(other, _)| {
                other.branch != solution.branch
                    || wrap_angle(other.q[joint] - solution.q[joint]).abs() > 1.5 * spacing
                    || other.manipulability <= solution.manipulability
            });
            let refined = (joint == 0 && local_maximum)
                .then(|| refine_family_sample(solver, robot, pose, tilt, solution))
                .flatten()
                .filter(|(w, _)| *w > solution.manipulability);
            match refined {
                Some((manipulability, q)) => StartCandidate {
                    label: format!("{} q1 = {:.3} deg", solution.branch, q[0].to_degrees()),
                    q,
                    manipulability,
                },
                None => StartCandidate { label, q, manipulability: solution.manipulability },
            }
        })
        .collect();
    Ok((candidates, Some(greedy)))
}

/// The distinct numerical solutions with the robot's tilt joint held (for such chains the
/// start rule's `tilt_joint` is that joint: see [`crate::run_problem::StartRule::BestRun`]).
fn numerical_candidates(robot: &Robot, pose: &Pose, tilt: f64) -> Result<Vec<StartCandidate>> {
    let found = numerical_solutions_at_tilt(robot, pose, tilt, None, true)?;
    Ok(found
        .iter()
        .enumerate()
        .map(|(i, outcome)| StartCandidate {
            label: format!("numerical #{}", i + 1),
            q: outcome.q,
            manipulability: Configuration::new(&robot.chain, &outcome.q).manipulability(),
        })
        .collect())
}

fn same_start(robot: &Robot, a: &JointVector, b: &JointVector) -> bool {
    robot.joints.iter().enumerate().all(|(i, joint)| {
        let difference = match joint.kind {
            JointKind::Revolute => wrap_angle(a[i] - b[i]),
            JointKind::Prismatic => a[i] - b[i],
        };
        difference.abs() <= SAME_START
    })
}

