//! Solving every grid point of a map through the fixed-tilt inverse kinematics: the closed
//! form where the chain has the paper's structure (a DH table, a URDF, modified DH, tool and
//! base offsets alike, see [`ClosedForm::new`]), otherwise the numerical inverse kinematics
//! from [`crate::ik::NUMERICAL_SEEDS`] deterministic starts, the tilt (the second positioner joint) held.
//!
//! Points are independent under [`BranchRule::MaxManipulability`] and are solved in parallel,
//! a few dozen per rayon task. Under [`BranchRule::Continuous`] each point depends on the one
//! before it on the walk, so the reference row is walked first, then every column outward from
//! it, the columns in parallel. Either way each point's result depends only on the map, never
//! on the number of threads or the order in which tasks run.

use rayon::prelude::*;

use super::definition::{BranchRule, MapDefinition};
use crate::error::{Error, Result};
use crate::ik::{
    ClosedForm, IkSolutions, Metrics, OutOfReach, SolutionChoice, choose_numerical_solution, choose_solution_with,
    fit_to_limits,
};
use crate::kinematics::{Configuration, JointVector, Pose, singular_values};
use crate::robot::Robot;

/// Points per parallel task under the maximum-manipulability rule: small enough that the
/// threads finish within a few points of each other, large enough that scheduling costs
/// nothing measurable.
const CHUNK_POINTS: usize = 32;

/// What one grid point reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointOutcome {
    /// A solution was found and chosen by the branch rule.
    Reachable(ReachedPoint),
    /// No solution: why.
    Unreachable(Unreachable),
}

impl PointOutcome {
    /// The reached point, if any.
    pub fn reached(&self) -> Option<&ReachedPoint> {
        match self {
            Self::Reachable(point) => Some(point),
            Self::Unreachable(_) => None,
        }
    }

    /// The manipulability (length³), for a reachable point.
    pub fn manipulability(&self) -> Option<f64> {
        self.reached().map(|p| p.manipulability)
    }
}

/// The solution a grid point reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachedPoint {
    /// The chosen joint vector (rad / length unit, padded), within the robot's limits.
    pub q: JointVector,
    /// Manipulability `sqrt(det(J Jᵀ))` at `q` (length³ for the paper's chain).
    pub manipulability: f64,
    /// Smallest singular value of the Jacobian at `q`.
    pub sigma_min: f64,
    /// Whether the fixed-tilt solutions form a one-parameter family here; `q` is then the
    /// family's best member.
    pub degenerate: bool,
}

/// Why a grid point has no solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unreachable {
    /// No branch reaches the pose at the fixed tilt; says how far out of reach.
    OutOfReach(OutOfReach),
    /// Solutions exist, but none fits the joint limits.
    OutsideLimits,
    /// Every branch failed the forward-kinematics check (a numerically ill-conditioned pose).
    Inaccurate,
    /// The pose's solutions form a family in the table angle, and the map asks for its members
    /// at [`MapDefinition::family_table_angle`], which do not reach the pose: other members
    /// do.
    NotAtFamilyTableAngle,
    /// The numerical inverse kinematics (for a chain without the closed form) converged from
    /// none of its [`crate::ik::NUMERICAL_SEEDS`] starts: most likely out of reach.
    NotFound,
}

impl Unreachable {
    /// A short word for CSV files: `out_of_reach`, `outside_limits`, `inaccurate`,
    /// `not_at_table_angle`, `not_found`.
    pub fn label(&self) -> &'static str {
        match self {
            Self::OutOfReach(_) => "out_of_reach",
            Self::OutsideLimits => "outside_limits",
            Self::Inaccurate => "inaccurate",
            Self::NotAtFamilyTableAngle => "not_at_table_angle",
            Self::NotFound => "not_found",
        }
    }
}

/// A computed map: the outcome of every grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct ManipulabilityMap {
    /// What was computed.
    pub definition: MapDefinition,
    /// The outcomes, row by row: point `[i, j]` is at `j * horizontal.points + i`.
    pub points: Vec<PointOutcome>,
    /// Manipulability (length³) below which a point counts as singular: the map file's, or
    /// [`super::DEFAULT_SINGULAR_FRACTION`] of the robot's length scale cubed.
    pub singular_threshold: f64,
    /// `None` when the points were solved in closed form; otherwise why the closed form does
    /// not apply to the chain (one line), the points having been solved numerically.
    pub numerical_because: Option<String>,
}

impl ManipulabilityMap {
    /// The outcome at grid point `[i, j]` (horizontal, vertical index).
    pub fn at(&self, [i, j]: [usize; 2]) -> &PointOutcome {
        &self.points[j * self.definition.horizontal.points + i]
    }

    /// The largest manipulability on the map (length³), 0 when no point is reachable.
    pub fn max_manipulability(&self) -> f64 {
        self.points.iter().filter_map(PointOutcome::manipulability).fold(0.0, f64::max)
    }

    /// How many points are reachable.
    pub fn reachable_count(&self) -> usize {
        self.points.iter().filter(|p| p.reached().is_some()).count()
    }
}

/// Computes `definition` for `robot`, calling `progress(n)` after each `n` points solved (from
/// any thread). Each point's result depends only on the map, never on the number of threads.
///
/// A chain without the closed form is solved numerically; its points are then never
/// `degenerate` and, the starts sampling a redundant chain's family of solutions, the maximum
/// rule reports the best sample. Fails with [`Error::InvalidInput`] when such a chain is asked
/// for a [`MapDefinition::family_table_angle`] or has fewer than two positioner joints.
pub fn compute_map(robot: &Robot, definition: &MapDefinition, progress: &(dyn Fn(usize) + Sync)) -> Result<ManipulabilityMap> {
    let (method, reason) = match ClosedForm::new(&robot.chain) {
        Ok(solver) => (Method::ClosedForm(solver.with_metrics(Metrics::Manipulability)), None),
        Err(Error::ClosedFormNotApplicable { reason }) => {
            let refuse = |what: &str, why: String| Err(Error::InvalidInput { what: what.to_string(), reason: why });
            if definition.family_table_angle.is_some() {
                return refuse("map.family_table_angle", format!("needs the closed-form inverse kinematics, which does not apply: {reason}"));
            }
            if robot.tilt_joint().is_none() {
                return refuse("robot", String::from("maps hold the tilt (the second positioner joint) fixed: the robot has none"));
            }
            (Method::Numerical, Some(reason))
        }
        Err(other) => return Err(other),
    };
    let evaluator = Evaluator { robot, method, definition };
    let points = match &definition.branch {
        BranchRule::MaxManipulability => evaluator.all_independent(progress)?,
        BranchRule::Continuous { reference, q } => evaluator.walk(*reference, q, progress)?,
    };
    let singular_threshold = definition
        .singular_threshold
        .unwrap_or_else(|| super::DEFAULT_SINGULAR_FRACTION * robot.length_scale().powi(3));
    Ok(ManipulabilityMap { definition: definition.clone(), points, singular_threshold, numerical_because: reason })
}

/// How grid points are solved.
// One evaluator per map: the size difference costs nothing.
#[allow(clippy::large_enum_variant)]
enum Method {
    /// The closed form: every solution, then the branch rule's pick.
    ClosedForm(ClosedForm),
    /// The numerical inverse kinematics from [`crate::ik::NUMERICAL_SEEDS`] deterministic starts.
    Numerical,
}

/// Solves single grid points.
struct Evaluator<'a> {
    robot: &'a Robot,
    method: Method,
    definition: &'a MapDefinition,
}

impl Evaluator<'_> {
    /// The outcome at `point` under `choice`; `solutions` is a reused buffer.
    fn evaluate(&self, solutions: &mut IkSolutions, point: [usize; 2], choice: &SolutionChoice) -> Result<PointOutcome> {
        let (pose, tilt) = self.definition.target(point);
        let solver = match &self.method {
            Method::ClosedForm(solver) => solver,
            Method::Numerical => {
                return match choose_numerical_solution(self.robot, &pose, tilt, choice, false, true) {
                    Ok(q) => Ok(self.reached(q, false)),
                    Err(Error::InvalidInput { .. }) => Ok(PointOutcome::Unreachable(Unreachable::NotFound)),
                    Err(Error::NoSolutionWithinLimits { .. }) => Ok(PointOutcome::Unreachable(Unreachable::OutsideLimits)),
                    Err(other) => Err(other),
                };
            }
        };
        let (chosen, degenerate) = match self.definition.family_table_angle {
            None => {
                let chosen = choose_solution_with(solver, solutions, self.robot, &pose, tilt, choice);
                (chosen, solutions.is_degenerate())
            }
            // Solved once more to learn whether the pose is degenerate before the family is
            // searched, which takes far longer than a solve.
            Some(q1) => match solver.solve_into(&pose, tilt, solutions) {
                Ok(()) if solutions.free_joint() == Some(0) => match self.family_member(solver, solutions, &pose, tilt, q1, choice) {
                    Err(Error::Unreachable(_)) => return Ok(PointOutcome::Unreachable(Unreachable::NotAtFamilyTableAngle)),
                    chosen => (chosen, true),
                },
                _ => {
                    let chosen = choose_solution_with(solver, solutions, self.robot, &pose, tilt, choice);
                    (chosen, solutions.is_degenerate())
                }
            },
        };
        let q = match chosen {
            Ok(q) => q,
            Err(Error::Unreachable(miss)) => return Ok(PointOutcome::Unreachable(Unreachable::OutOfReach(miss))),
            Err(Error::NoSolutionWithinLimits { .. }) => return Ok(PointOutcome::Unreachable(Unreachable::OutsideLimits)),
            // Every branch was solved but none reproduced the pose to the tolerance.
            Err(Error::InvalidInput { .. }) => return Ok(PointOutcome::Unreachable(Unreachable::Inaccurate)),
            Err(other) => return Err(other),
        };
        Ok(self.reached(q, degenerate))
    }

    /// The reached point at `q`, with `w` and σ_min there.
    fn reached(&self, q: JointVector, degenerate: bool) -> PointOutcome {
        let configuration = Configuration::new(&self.robot.chain, &q);
        let jacobian = configuration.jacobian();
        PointOutcome::Reachable(ReachedPoint {
            q,
            manipulability: configuration.manipulability(),
            sigma_min: singular_values(jacobian, self.robot.dof()).smallest(),
            degenerate,
        })
    }

    /// The member of a degenerate pose's family at table angle `q1` (rad) that `choice`
    /// prefers among those within the joint limits; `solutions` is overwritten.
    fn family_member(&self, solver: &ClosedForm, solutions: &mut IkSolutions, pose: &Pose, tilt: f64, q1: f64, choice: &SolutionChoice) -> Result<JointVector> {
        solver.solve_with_table_angle(pose, tilt, q1, solutions)?;
        let score = |q: &JointVector| match choice {
            SolutionChoice::MaxManipulability => -Configuration::new(&self.robot.chain, q).manipulability(),
            SolutionChoice::NearestTo(target) => (q - target).rows(0, self.robot.dof()).norm(),
        };
        let preferred = |q: &JointVector| match choice {
            SolutionChoice::MaxManipulability => *q,
            SolutionChoice::NearestTo(target) => *target,
        };
        if solutions.is_empty() {
            return Err(Error::InvalidInput {
                what: String::from("inverse kinematics"),
                reason: String::from("no branch passed the forward-kinematics check"),
            });
        }
        let solutions = solutions.solutions();
        let mut fitted = solutions.iter().filter_map(|s| fit_to_limits(self.robot, &s.q, &preferred(&s.q)).ok());
        let first = fitted.next().ok_or(Error::NoSolutionWithinLimits { solutions: solutions.len(), closest: String::new() })?;
        Ok(fitted.fold(first, |best, q| if score(&q) < score(&best) { q } else { best }))
    }

    /// Every point under the maximum-manipulability rule, in parallel chunks of
    /// [`CHUNK_POINTS`] points.
    fn all_independent(&self, progress: &(dyn Fn(usize) + Sync)) -> Result<Vec<PointOutcome>> {
        let columns = self.definition.horizontal.points;
        let choice = SolutionChoice::MaxManipulability;
        let mut points = vec![PointOutcome::Unreachable(Unreachable::Inaccurate); self.definition.len()];
        points.par_chunks_mut(CHUNK_POINTS).enumerate().try_for_each_init(IkSolutions::new, |solutions, (chunk, slots)| {
            for (k, slot) in slots.iter_mut().enumerate() {
                let index = chunk * CHUNK_POINTS + k;
                *slot = self.evaluate(solutions, [index % columns, index / columns], &choice)?;
            }
            progress(slots.len());
            Ok::<(), Error>(())
        })?;
        Ok(points)
    }

    /// Every point under the continuity rule: the reference row outward from the reference
    /// point, then each column outward from the reference row (columns in parallel).
    fn walk(&self, [i0, j0]: [usize; 2], reference: &JointVector, progress: &(dyn Fn(usize) + Sync)) -> Result<Vec<PointOutcome>> {
        let (columns, rows) = (self.definition.horizontal.points, self.definition.vertical.points);
        let mut solutions = IkSolutions::new();
        let mut row = vec![None; columns];
        // The configuration each reference-row point hands on to its column: its own, or, when
        // it is unreachable, the one it was handed.
        let mut seeds = vec![*reference; columns];
        let reference_outcome = self.evaluate(&mut solutions, [i0, j0], &SolutionChoice::NearestTo(*reference))?;
        seeds[i0] = reference_outcome.reached().map_or(*reference, |p| p.q);
        row[i0] = Some(reference_outcome);
        for direction in [Direction::Up, Direction::Down] {
            let mut seed = seeds[i0];
            for i in direction.from(i0, columns) {
                let outcome = self.evaluate(&mut solutions, [i, j0], &SolutionChoice::NearestTo(seed))?;
                seed = outcome.reached().map_or(seed, |p| p.q);
                seeds[i] = seed;
                row[i] = Some(outcome);
            }
        }
        progress(columns);
        let columns_solved: Vec<Vec<PointOutcome>> = (0..columns)
            .into_par_iter()
            .map_init(IkSolutions::new, |solutions, i| {
                let mut column = vec![PointOutcome::Unreachable(Unreachable::Inaccurate); rows];
                column[j0] = row[i].unwrap_or(PointOutcome::Unreachable(Unreachable::Inaccurate));
                for direction in [Direction::Up, Direction::Down] {
                    let mut seed = seeds[i];
                    for j in direction.from(j0, rows) {
                        let outcome = self.evaluate(solutions, [i, j], &SolutionChoice::NearestTo(seed))?;
                        seed = outcome.reached().map_or(seed, |p| p.q);
                        column[j] = outcome;
                    }
                }
                progress(rows - 1);
                Ok(column)
            })
            .collect::<Result<_>>()?;
        Ok((0..rows).flat_map(|j| columns_solved.iter().map(move |column| column[j])).collect())
    }
}

/// Which way a walk leaves its start along a grid line.
#[derive(Debug, Clone, Copy)]
enum Direction {
    Up,
    Down,
}

impl Direction {
    /// The indices after `start` on a line of `len` points, in walking order.
    fn from(self, start: usize, len: usize) -> Box<dyn Iterator<Item = usize>> {
        match self {
            Self::Up => Box::new(start + 1..len),
            Self::Down => Box::new((0..start).rev()),
        }
    }
}
