//! The `global` controller: plan the self-motion over the whole seam, then follow it.
//! Its settings are [`GlobalSettings`] (`[controller.global]`).
//!
//! 1. The global programme ([`crate::global`]) finds the grid path that maximises the
//!    smallest manipulability along the seam from the problem's start rule (any branch at a
//!    start tilt, any tilt for `tilt = "any"`), refining its grid as `bound` does within
//!    [`GlobalSettings`].
//! 2. That path is unwrapped and smoothed into a joint reference `r_k`
//!    ([`crate::global::schedule`]).
//! 3. The QP ([`QpController`]) follows the seam with the reference as its secondary task: the
//!    ascent `λ qd_ref` ([`SecondaryObjective::Ascent`]) with `qd_ref = (r_{k+1} − q_k)/dt` in place of `α ∇w`, so that
//!    in the task's null space the rate tracks the reference (and corrects drift from it)
//!    while the task, the rate box and the position damper hold as for `qp`.
//!
//! 4. A Newton correction after the QP: the QP's step is linear in `q`, so the tool misses the
//!    next seam pose by a second-order error (2.8e-4 in on example 2 at the plan's rates);
//!    the rate is corrected by `J(q⁺)⁺ e(q⁺) / dt` from the predicted configuration
//!    `q⁺ = q + dt·qd`, clamped into the same rate and position bounds.
//!
//! The run starts at the path's start, not at the start rule's own choice.

use super::{BoundReport, BoundSettings, best_possible, layer::JointSpace, schedule};
use crate::controller::global::GlobalSettings;
use crate::controller::pinv::pseudo_inverse;
use crate::controller::{Controller, ControllerKind, ControllerSettings, QpController, SecondaryObjective, StepInput, StepOutput};
use crate::error::{Error, Result};
use crate::ik::fit_to_limits;
use crate::kinematics::{Configuration, JointVector};
use crate::limits::JointLimitSet;
use crate::planner::follow_seam;
use crate::run_problem::RunProblem;
use crate::task::TaskMode;
use crate::task::Task;
use crate::trajectory::Trajectory;

/// The QP with a planned joint reference as its secondary task.
#[derive(Debug)]
pub struct GlobalController {
    qp: QpController,
    reference: Vec<JointVector>,
    mode: TaskMode,
    limits: JointLimitSet,
    damping: f64,
    cutoff: f64,
    step: usize,
}

impl GlobalController {
    /// Follows `reference` (one joint vector per step, rad) in task `mode` with the QP of
    /// `settings` within `limits`.
    pub fn new(mode: TaskMode, reference: Vec<JointVector>, settings: &ControllerSettings, limits: JointLimitSet) -> Result<Self> {
        let qp = QpController::new(mode, settings, limits.clone())?;
        Ok(Self { qp, reference, mode, limits, damping: settings.qp.damping, cutoff: settings.pseudo_inverse_cutoff, step: 0 })
    }
}

impl Controller for GlobalController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Global
    }

    fn step(&mut self, input: &StepInput<'_>) -> StepOutput {
        let index = (self.step + 1).min(self.reference.len() - 1);
        self.step += 1;
        let target_rate = (self.reference[index] - input.configuration.q()) / input.dt;
        // The QP minimises ½λ‖qd‖² − cᵀqd in the task's null space: c = λ qd_ref puts the
        // optimum at qd_ref (the rate-change penalty only delays it, as it does for `qp`).
        let ascent = target_rate * self.damping;
        let mut output = self.qp.step_with(input, &SecondaryObjective::Ascent(ascent));
        let q = input.configuration.q();
        let predicted = Configuration::new(input.chain, &(q + output.rate * input.dt));
        let miss = Task::new(self.mode, &predicted, input.desired);
        let correction = pseudo_inverse(&miss.jacobian, self.cutoff) * miss.error / input.dt;
        let bounds = self.limits.rate_bounds(q, None, input.dt);
        if correction.iter().all(|c| c.is_finite()) {
            for j in 0..self.limits.dof() {
                output.rate[j] = (output.rate[j] + correction[j]).clamp(bounds.lower[j].min(output.rate[j]), bounds.upper[j].max(output.rate[j]));
            }
        }
        // `task_residual` stays the QP's: the correction is not task velocity left undone.
        output
    }
}

/// The programme's plan for `problem` and the run that follows it, calling `on_step(k)` after
/// each step: the trajectory and, when the run failed part-way, why (as
/// [`crate::planner::follow_seam`]). Fails on bad settings and when the programme finds no path.
pub fn plan_global(problem: &RunProblem, on_step: &mut dyn FnMut(usize)) -> Result<(Trajectory, Option<Error>, BoundReport)> {
    let bound = planned_bound(problem)?;
    let (trajectory, failure) = follow_plan(problem, &bound, on_step)?;
    Ok((trajectory, failure, bound))
}

/// The bound's settings for planning with `settings`.
pub fn bound_settings(settings: &GlobalSettings) -> BoundSettings {
    BoundSettings {
        finest_grid_deg: settings.finest_grid_deg,
        tolerance: settings.tolerance,
        time_budget_s: settings.time_budget_s,
        ..BoundSettings::default()
    }
}

/// The last problem planned and its plan: `compare` shows the bracket of the plan its
/// `global` run followed without planning twice.
static LAST_PLAN: std::sync::Mutex<Option<(RunProblem, BoundReport)>> = std::sync::Mutex::new(None);

/// The bound `global` plans with for `problem` (its start rule, `[controller.global]`),
/// computed once per problem in a row.
pub fn planned_bound(problem: &RunProblem) -> Result<BoundReport> {
    let settings = &problem.controller;
    if let Some((field, reason)) = settings.global.check() {
        return Err(Error::InvalidField { file: problem.file.clone(), field: field.into(), reason });
    }
    let mut last = LAST_PLAN.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((planned, bound)) = last.as_ref()
        && planned == problem
    {
        return Ok(bound.clone());
    }
    let bound = best_possible(problem, None, &bound_settings(&settings.global))?;
    *last = Some((problem.clone(), bound.clone()));
    Ok(bound)
}

/// The run that follows `bound`'s best path on `problem`, and its failure if it failed
/// part-way.
pub fn follow_plan(
    problem: &RunProblem,
    bound: &BoundReport,
    on_step: &mut dyn FnMut(usize),
) -> Result<(Trajectory, Option<Error>)> {
    let robot = &problem.robot;
    let seam = &problem.seam;
    let mut start = JointVector::zeros();
    start.as_mut_slice()[..7].copy_from_slice(&bound.path.nodes[0].q);
    let start = fit_to_limits(robot, &start, &start).map_err(|miss| Error::InvalidInput {
        what: "the global plan's start".into(),
        reason: format!("joint {} misses its limits by {:.3e}", miss.joint + 1, miss.excess),
    })?;
    let space = JointSpace::new(robot, seam.dt())?;
    let reference = schedule::reference(&space, &bound.path.nodes, &start, problem.controller.global.smoothing_half_window);
    let limits = JointLimitSet::new(robot, &problem.controller.qp.damper());
    let mut controller = GlobalController::new(seam.task(), reference, &problem.controller, limits)?;
    Ok(follow_seam(robot, seam, &start, &mut controller, on_step))
}
