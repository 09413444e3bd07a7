//! The QP's two solvers side by side along a seam.

use rp_planner::controller::{Controller, QpController, QpSolverKind, StepInput, StepOutcome};
use rp_planner::kinematics::{Configuration, JointVector};
use rp_planner::limits::JointLimitSet;
use rp_planner::Problem;

/// Clarabel's tolerance when it serves as the reference for the active-set solver.
pub const REFERENCE_TOLERANCE: f64 = 1e-10;

/// How closely the two solvers agreed along a seam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Steps compared.
    pub steps: usize,
    /// Largest `|qd_active_set − qd_clarabel|` of any joint, over its rate limit.
    pub worst: f64,
    /// The step where it was largest.
    pub worst_step: usize,
    /// Largest KKT violation of the active-set solution (see `BoxQp::kkt_violation`).
    pub worst_kkt: f64,
    /// Steps where Clarabel found no solution at the reference tolerance.
    pub reference_failed: usize,
    /// Largest amount by which the active-set objective exceeds Clarabel's, relative to the
    /// gradient scale (≤ 0 when the active set is always at least as good).
    pub worst_objective_excess: f64,
}

/// Follows `problem`'s seam with the QP on the active-set solver and, at every step, solves the
/// same step with Clarabel at [`REFERENCE_TOLERANCE`] (both otherwise with the problem's
/// settings). A step either solver could not solve is an error naming it.
pub fn compare_solvers(problem: &Problem) -> Result<Agreement, String> {
    let run_problem = problem.run_problem().map_err(|e| e.to_string())?;
    let (seam, start) = (&run_problem.seam, run_problem.start);
    let mut settings = problem.controller;
    settings.qp.solver = QpSolverKind::ActiveSet;
    let limits = JointLimitSet::new(&problem.robot, &settings.qp.damper());
    let mut active_set = QpController::new(seam.task(), &settings, limits.clone()).map_err(|e| e.to_string())?;
    settings.qp.solver = QpSolverKind::Clarabel;
    settings.qp.tolerance = REFERENCE_TOLERANCE;
    settings.qp.max_iterations = settings.qp.max_iterations.max(100);
    let mut clarabel = QpController::new(seam.task(), &settings, limits.clone()).map_err(|e| e.to_string())?;
    let chain = &problem.robot.chain;
    let n = problem.robot.dof();
    let mut agreement = Agreement {
        steps: 0,
        worst: 0.0,
        worst_step: 0,
        worst_kkt: 0.0,
        reference_failed: 0,
        worst_objective_excess: f64::NEG_INFINITY,
    };
    let (mut q, mut previous_rate) = (start, JointVector::zeros());
    for k in 0..seam.step_count() {
        let desired = seam.desired_pose(k + 1);
        let configuration = Configuration::new(chain, &q);
        let input = StepInput { chain, configuration: &configuration, previous_rate: &previous_rate, desired: &desired, dt: seam.dt() };
        let exact = active_set.step(&input);
        let reference = clarabel.step(&input);
        if exact.status.outcome != StepOutcome::Solved {
            return Err(format!("step {k}: active set {:?}", exact.status.outcome));
        }
        let program = active_set.last_program().box_qp();
        agreement.worst_kkt = agreement.worst_kkt.max(program.kkt_violation(&exact.rate));
        agreement.steps += 1;
        q += exact.rate * seam.dt();
        previous_rate = exact.rate;
        if !matches!(reference.status.outcome, StepOutcome::Solved | StepOutcome::AlmostSolved) {
            agreement.reference_failed += 1;
            continue;
        }
        let excess = (program.objective(&exact.rate) - program.objective(&reference.rate))
            / program.gradient_scale(&exact.rate).max(1.0);
        agreement.worst_objective_excess = agreement.worst_objective_excess.max(excess);
        for j in 0..n {
            let difference = (exact.rate[j] - reference.rate[j]).abs() / limits.velocity()[j];
            if difference > agreement.worst {
                agreement.worst = difference;
                agreement.worst_step = k;
            }
        }
    }
    Ok(agreement)
}
