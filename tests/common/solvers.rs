//! The QP's two solvers side by side along a seam.
//!
//! The reference is Clarabel (the library's backend, [`ClarabelSolver`]) on the very program the
//! active-set solver solved at that step, built afresh for every step and solved to tight
//! tolerances three times: [`TIGHT_TOLERANCE`] with iterative refinement, [`REFERENCE_TOLERANCE`]
//! and [`LOOSE_TOLERANCE`] without (refinement sometimes keeps Clarabel from converging to
//! 1e-12); the first of them that Clarabel reports solved is the reference, or, if none is,
//! the first solved to its reduced accuracy.
//! Solving the active set's own program matters at a step from rest: there the program depends
//! on the solver's first rate (the feed-forward), so two controllers run side by side solve two
//! different programs.
//!
//! A joint whose box is a single point (the velocity damper at a limit) is fixed there and
//! removed from the reference's program: the box then has no interior, and Clarabel stalls at
//! its iteration limit (on such a step the Clarabel backend of a run stalls the same way and
//! falls back, flagged `fallback_max_iterations`).
//!
//! An interior-point method stops at a duality gap, and the gap bounds the error of its rates
//! only through the curvature: for a program whose Hessian has smallest eigenvalue `λ`,
//! `½ λ ‖x − x*‖² ≤ f(x) − f(x*)`. The random problems have Hessians conditioned up to 1e9
//! (`λ` as small as the damping, 1e-4, against `w_t JᵀJ` up to 1e5), and there even the tight
//! Clarabel is off by up to 1e-4 of a rate limit while the active-set rates meet the KKT
//! conditions to round-off. So a step agrees when the two rates are within 1e-6 of the rate
//! limits, or, where they are not, within Clarabel's own certified error
//! `sqrt(2 (f(x_clarabel) − f(x_active_set)) / λ)` (plus round-off of the cost difference):
//! the active-set rates are then the optimum Clarabel approximates.

use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder};
use rp_planner::controller::box_qp::{BoxQp, TrackingQp};
use rp_planner::controller::clarabel_solver::{ClarabelSolver, COST_SCALE};
use rp_planner::controller::{Controller, QpController, QpSolverKind, StepInput, StepOutcome};
use rp_planner::kinematics::{Configuration, JointVector, MAX_JOINTS};
use rp_planner::limits::JointLimitSet;
use rp_planner::Problem;

/// Clarabel's tolerances (gap in the program's cost units, feasibility) for the refined reference.
pub const TIGHT_TOLERANCE: f64 = 1e-12;
/// ... and for the unrefined ones.
pub const REFERENCE_TOLERANCE: f64 = 1e-10;
pub const LOOSE_TOLERANCE: f64 = 1e-8;

/// How closely the two solvers agreed along a seam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Steps compared.
    pub steps: usize,
    /// Largest `|qd_active_set − qd_clarabel|` of any joint, over its rate limit.
    pub worst: f64,
    /// The step where it was largest.
    pub worst_step: usize,
    /// Steps where that difference exceeds 1e-6 of a rate limit.
    pub steps_beyond_1e6: usize,
    /// Largest difference over what is allowed (1e-6 of the rate limit, or Clarabel's certified
    /// error where that is larger): ≤ 1 when every step agrees.
    pub worst_over_allowed: f64,
    /// The condition number of the Hessian at the worst step.
    pub worst_condition: f64,
    /// Largest KKT violation of the active-set solution (see `BoxQp::kkt_violation`).
    pub worst_kkt: f64,
    /// Steps where no Clarabel reference gave a solution, and what the references said at the
    /// first of them.
    pub reference_failed: usize,
    pub first_failure: Option<[StepOutcome; 3]>,
    /// Largest amount by which the active-set objective exceeds Clarabel's, relative to the
    /// gradient scale (≤ 0 when the active set is always at least as good).
    pub worst_objective_excess: f64,
}

fn reference_settings(tolerance: f64, refine: bool) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .equilibrate_enable(false)
        .max_iter(200)
        .tol_gap_abs(tolerance * COST_SCALE)
        .tol_gap_rel(1e-15)
        .tol_feas(tolerance)
        .tol_ktratio(tolerance)
        .iterative_refinement_enable(refine)
        .build()
        .expect("valid settings")
}

/// The smallest eigenvalue of the program's Hessian and its condition number.
fn curvature(program: &BoxQp) -> (f64, f64) {
    let n = program.dof;
    let h = nalgebra::DMatrix::from_fn(n, n, |r, c| program.hessian[(r, c)]);
    let eigen = h.symmetric_eigenvalues();
    (eigen.min(), eigen.max() / eigen.min())
}

/// The program with every joint whose box is a single point fixed there and removed (an
/// interior-point method cannot start inside an empty interior: Clarabel stalls at its
/// iteration limit on such a program), and the original index of each remaining joint.
fn without_pinned(program: &TrackingQp) -> (TrackingQp, [usize; MAX_JOINTS]) {
    let mut reduced = TrackingQp::zeros(0, program.task_dimension);
    reduced.tracking_weight = program.tracking_weight;
    reduced.target = program.target;
    let mut free = [0; MAX_JOINTS];
    for j in 0..program.dof {
        if program.lower[j] == program.upper[j] {
            reduced.target -= program.jacobian.column(j) * program.lower[j];
            continue;
        }
        let r = reduced.dof;
        free[r] = j;
        reduced.jacobian.set_column(r, &program.jacobian.column(j));
        reduced.diagonal[r] = program.diagonal[j];
        reduced.linear[r] = program.linear[j];
        reduced.lower[r] = program.lower[j];
        reduced.upper[r] = program.upper[j];
        reduced.dof += 1;
    }
    (reduced, free)
}

/// The full rate from the reduced program's: pinned joints at their point.
fn expand(rate: &JointVector, free: &[usize; MAX_JOINTS], program: &TrackingQp) -> JointVector {
    let mut full = program.lower;
    let reduced = (0..program.dof).filter(|&j| program.lower[j] != program.upper[j]).count();
    for r in 0..reduced {
        full[free[r]] = rate[r];
    }
    full
}

/// Follows `problem`'s seam with the QP on the active-set solver and, at every step, solves the
/// same program with Clarabel (module docs). A step the active-set solver could not solve is
/// an error naming it.
pub fn compare_solvers(problem: &Problem) -> Result<Agreement, String> {
    let run_problem = problem.run_problem().map_err(|e| e.to_string())?;
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let mut settings = problem.controller;
    settings.qp.solver = QpSolverKind::ActiveSet;
    let limits = JointLimitSet::new(&problem.robot, &settings.qp.damper());
    let mut active_set = QpController::new(seam.task(), &settings, limits.clone()).map_err(|e| e.to_string())?;
    let chain = &problem.robot.chain;
    let n = problem.robot.dof();
    let mut agreement = Agreement {
        steps: 0,
        worst: 0.0,
        worst_step: 0,
        steps_beyond_1e6: 0,
        worst_over_allowed: 0.0,
        worst_condition: 0.0,
        worst_kkt: 0.0,
        reference_failed: 0,
        first_failure: None,
        worst_objective_excess: f64::NEG_INFINITY,
    };
    let (mut q, mut previous_rate) = (start, JointVector::zeros());
    for k in 0..seam.step_count() {
        let desired = seam.desired_pose(k + 1);
        let configuration = Configuration::new(chain, &q);
        let input = StepInput { chain, configuration: &configuration, previous_rate: &previous_rate, desired: &desired, dt: seam.dt() };
        let exact = active_set.step(&input);
        if exact.status.outcome != StepOutcome::Solved {
            return Err(format!("step {k}: active set {:?}", exact.status.outcome));
        }
        let program = active_set.last_program().box_qp();
        let (tracking, free) = without_pinned(active_set.last_program());
        agreement.worst_kkt = agreement.worst_kkt.max(program.kkt_violation(&exact.rate));
        agreement.steps += 1;
        q += exact.rate * seam.dt();
        previous_rate = exact.rate;
        let mut solved = None;
        let mut almost = None;
        let mut outcomes = [StepOutcome::Solved; 3];
        for (i, (tolerance, refine)) in [(TIGHT_TOLERANCE, true), (REFERENCE_TOLERANCE, false), (LOOSE_TOLERANCE, false)].into_iter().enumerate() {
            let mut solver = ClarabelSolver::with_clarabel_settings(tracking.dof, false, reference_settings(tolerance, refine));
            match solver.solve(&tracking) {
                Ok((rate, StepOutcome::Solved, _)) => {
                    solved = Some(expand(&rate, &free, active_set.last_program()));
                    break;
                }
                Ok((rate, StepOutcome::AlmostSolved, _)) => {
                    outcomes[i] = StepOutcome::AlmostSolved;
                    almost = almost.or(Some(expand(&rate, &free, active_set.last_program())));
                }
                Ok((_, outcome, _)) => outcomes[i] = outcome,
                Err(failure) => outcomes[i] = StepOutcome::Fallback(failure),
            }
        }
        let reference = solved.or(almost);
        let Some(reference) = reference else {
            agreement.reference_failed += 1;
            agreement.first_failure = agreement.first_failure.or(Some(outcomes));
            continue;
        };
        let scale = program.gradient_scale(&exact.rate).max(1.0);
        let cost_excess = program.objective(&reference) - program.objective(&exact.rate);
        agreement.worst_objective_excess = agreement.worst_objective_excess.max(-cost_excess / scale);
        // Clarabel's certified distance from the optimum, with the round-off of the cost
        // difference (a few ulps of the terms that make up the cost).
        let (lambda, condition) = curvature(&program);
        let roundoff = 1e-14 * scale * (1.0 + reference.amax());
        let certified = (2.0 * (cost_excess.max(0.0) + roundoff) / lambda).sqrt();
        let mut beyond = false;
        for j in 0..n {
            let limit = limits.velocity()[j];
            let difference = (exact.rate[j] - reference[j]).abs();
            beyond |= difference > 1e-6 * limit;
            agreement.worst_over_allowed = agreement.worst_over_allowed.max(difference / (1e-6 * limit).max(certified));
            if difference / limit > agreement.worst {
                agreement.worst = difference / limit;
                agreement.worst_step = k;
                agreement.worst_condition = condition;
            }
        }
        agreement.steps_beyond_1e6 += usize::from(beyond);
    }
    Ok(agreement)
}
