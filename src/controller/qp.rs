//! One quadratic program per step over the joint rates, with tracking in the cost so that
//! every constraint is a per-joint box.
//!
//! With `n` joints, task dimension `m`, task Jacobian `J` (m×n), task velocity `v = dX/dt`,
//! manipulability gradient `∇w`, the previous rate `p` and the per-joint box `[l, u]` of
//! [`crate::limits`] intersected with the step cap `|qd_j| ≤ max_step / dt`:
//!
//! ```text
//! minimise    ½ w_t ‖J qd − v̂‖² + ½ λ ‖qd‖² + ½ μ ‖qd − p‖² − α ∇wᵀ qd
//! subject to  l ≤ qd ≤ u
//! with        v̂ = v − ½ dt Σᵢ pᵢ (∂J/∂qᵢ) p              (second-order feed-forward)
//! ```
//!
//! `w_t` is `tracking_weight`, `λ` `damping`, `μ` `rate_change_weight` (0 at a step whose
//! previous rate is 0: the first step, so that the climb starts at once), `α`
//! `manipulability_gain`. `v̂` corrects the task velocity for the curvature of the motion over
//! one step (the pose after `dt` is `X + dt J qd + ½ dt² Σᵢ qdᵢ (∂J/∂qᵢ) qd` to second order;
//! `p` stands in for `qd`). The program is always feasible (the box contains 0 unless
//! acceleration bounds forbid it, and those are dropped per joint when they would empty the
//! box); what cannot be tracked shows up as the task residual `‖J qd − v̂‖`.
//!
//! As a box QP `min ½ qdᵀH qd + gᵀqd` ([`BoxQp`](super::box_qp::BoxQp)):
//! `H = w_t JᵀJ + (λ + μ) I`, `g = −w_t Jᵀ v̂ − μ p − α ∇w`. Without active bounds the optimum
//! solves `H qd = −g`. Two solvers ([`QpSolverKind`]): Clarabel's interior point on this box
//! QP ([`super::clarabel_solver`]), or the exact active-set method of [`super::active_set`],
//! warm-started from the previous step.
//!
//! With `[downhand]` ([`crate::downhand`]) the program gains the bound's inequality
//! `∇θᵀ qd − σ ≤ (θ_max − θ)/dt` with a slack `σ ≥ 0` (rad/s, linear cost
//! [`crate::downhand::BOUND_PENALTY`]` · σ`), and the pull toward gravity adds
//! `−weight · ∇cos θ` to `g`; the row and the pull come from
//! [`crate::downhand::Downhand::row`]. The row is not a box constraint, so only the Clarabel
//! backend takes it (problem validation rejects `[downhand]` with `solver = "active_set"`).

use super::active_set::ActiveSetSolver;
use super::box_qp::TrackingQp;
use super::clarabel_solver::ClarabelSolver;
use super::pinv::pseudo_inverse;
pub use super::qp_settings::{QpFailure, QpSettings, QpSolverKind};
use super::{
    Controller, ControllerKind, ControllerSettings, StepInput, StepKinematics, StepOutcome,
    StepOutput, StepStatus,
};
use crate::downhand::{Downhand, DownhandRow};
use crate::error::{Error, Result};
use crate::kinematics::{Hessian, JointVector, manipulability_and_gradient};
use crate::limits::{JointLimitSet, RateBounds};
use crate::task::TaskMode;
use nalgebra::Vector6;

/// What the QP pursues besides tracking, in place of the manipulability ascent: the hook for
/// controllers built on this one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SecondaryObjective {
    /// `−α ∇w(q)ᵀ qd` with `α` from the settings (what [`Controller::step`] uses).
    Manipulability,
    /// `−cᵀ qd` for a caller-supplied ascent direction `c` (padded; cost per rad/s).
    Ascent(JointVector),
    /// `½ κ (qd_j − r)²`: pull the rate of joint `joint` (0-based) towards `rate` (rad/s /
    /// length unit/s) with weight `weight` (κ ≥ 0, s²/rad²).
    JointRate {
        /// The joint (0-based).
        joint: usize,
        /// The target rate.
        rate: f64,
        /// κ.
        weight: f64,
    },
}

/// The solver behind a QP controller.
#[derive(Debug)]
enum Backend {
    Clarabel(Box<ClarabelSolver>),
    ActiveSet(ActiveSetSolver),
}

/// Why `[downhand]` cannot go with the active-set solver.
pub const DOWNHAND_NEEDS_CLARABEL: &str =
    "`downhand` requires `controller.qp.solver = \"clarabel\"`: the active-set solver takes box constraints only";

/// The QP controller: the program above, one solve per step, solver reused.
#[derive(Debug)]
pub struct QpController {
    mode: TaskMode,
    settings: QpSettings,
    cutoff: f64,
    limits: JointLimitSet,
    step_cap: JointVector,
    program: TrackingQp,
    backend: Backend,
    downhand: Option<Downhand>,
}

impl QpController {
    /// A QP controller for task `mode` with `settings.qp`, using `settings.pseudo_inverse_cutoff`
    /// for its fallback step, and the robot's `limits`.
    pub fn new(
        mode: TaskMode,
        settings: &ControllerSettings,
        limits: JointLimitSet,
    ) -> Result<Self> {
        let qp = settings.qp;
        qp.check().map_err(|fault| Error::SolverSetup { reason: format!("controller.qp.{}: {}", fault.field, fault.reason) })?;
        let (n, m) = (limits.dof(), mode.dimension());
        let with_downhand = settings.downhand.is_some();
        let backend = match qp.solver {
            QpSolverKind::Clarabel => {
                Backend::Clarabel(Box::new(ClarabelSolver::new(n, with_downhand, &qp)?))
            }
            QpSolverKind::ActiveSet if with_downhand => {
                return Err(Error::SolverSetup { reason: DOWNHAND_NEEDS_CLARABEL.to_string() });
            }
            QpSolverKind::ActiveSet => Backend::ActiveSet(ActiveSetSolver::new(qp.max_iterations)),
        };
        Ok(Self {
            mode,
            settings: qp,
            cutoff: settings.pseudo_inverse_cutoff,
            step_cap: limits.in_joint_units(qp.max_step_deg),
            limits,
            program: TrackingQp::zeros(n, m),
            backend,
            downhand: settings.downhand,
        })
    }

    /// The QP settings.
    pub fn settings(&self) -> &QpSettings {
        &self.settings
    }

    /// The program of the last step (for inspection, or to solve it another way).
    pub fn last_program(&self) -> &TrackingQp {
        &self.program
    }

    /// One step pursuing `secondary` besides tracking ([`Controller::step`] is
    /// `step_with(input, &SecondaryObjective::Manipulability)`).
    pub fn step_with(&mut self, input: &StepInput<'_>, secondary: &SecondaryObjective) -> StepOutput {
        let kinematics = StepKinematics::new(self.mode, input);
        let previous = input.previous_rate;
        let moving = previous.iter().any(|&r| r != 0.0);
        let wants_gradient = matches!(secondary, SecondaryObjective::Manipulability)
            && self.settings.manipulability_gain != 0.0;
        let feed_forward = self.settings.feed_forward;
        let hessian = (wants_gradient || feed_forward).then(|| input.configuration.hessian(input.chain));
        let ascent = match (secondary, &hessian) {
            (SecondaryObjective::Manipulability, Some(hessian)) if wants_gradient => {
                let (_, gradient) = manipulability_and_gradient(input.configuration.jacobian(), hessian);
                gradient * self.settings.manipulability_gain
            }
            (SecondaryObjective::Ascent(ascent), _) => *ascent,
            _ => JointVector::zeros(),
        };
        let acceleration_previous = self.settings.acceleration_limits.then_some(previous);
        let mut bounds = self.limits.rate_bounds(input.configuration.q(), acceleration_previous, input.dt);
        self.cap(&mut bounds, input.dt);
        let rate_change_weight = if moving { self.settings.rate_change_weight } else { 0.0 };
        let downhand = self.downhand.map(|downhand| downhand.row(input.configuration, input.dt));
        let solve = |this: &mut Self, velocity: &Vector6<f64>| {
            this.fill(&kinematics, velocity, &bounds, previous, rate_change_weight, downhand.as_ref());
            this.add_secondary(secondary, &ascent);
            this.solve_program()
        };
        // The feed-forward predicts this step's curvature from the previous rate; from rest
        // there is none, so a first solve supplies the prediction and a second uses it.
        let velocity = match &hessian {
            Some(hessian) if feed_forward && moving => self.fed_forward(&kinematics, hessian, previous, input),
            _ => kinematics.velocity,
        };
        let mut solved = solve(self, &velocity);
        if let (Some(hessian), true, Ok((rate, _, first_iterations))) = (&hessian, feed_forward && !moving, solved) {
            let velocity = self.fed_forward(&kinematics, hessian, &rate, input);
            solved = solve(self, &velocity)
                .map(|(rate, outcome, iterations)| (rate, outcome, iterations + first_iterations));
        }
        let (rate, outcome, iterations) = match solved {
            Ok(solved) => solved,
            Err(failure) => (self.fallback(&kinematics, input), StepOutcome::Fallback(failure), 0),
        };
        StepOutput {
            rate,
            status: StepStatus {
                outcome,
                acceleration_relaxed: bounds.acceleration_relaxed,
                task_exceeds_rate_limit: false,
                singular: false,
            },
            iterations,
            task_residual: self.program.residual(&rate),
        }
    }

    /// Adds the secondary objective's terms to the filled program.
    fn add_secondary(&mut self, secondary: &SecondaryObjective, ascent: &JointVector) {
        let n = self.limits.dof();
        for j in 0..n {
            self.program.linear[j] -= ascent[j];
        }
        if let &SecondaryObjective::JointRate { joint, rate, weight } = secondary
            && joint < n
        {
            self.program.diagonal[joint] += weight;
            self.program.linear[joint] -= weight * rate;
        }
    }

    /// Solves the filled program with the configured solver.
    fn solve_program(&mut self) -> std::result::Result<(JointVector, StepOutcome, u32), QpFailure> {
        match &mut self.backend {
            Backend::Clarabel(solver) => solver.solve(&self.program),
            Backend::ActiveSet(solver) => solver
                .solve(&self.program.box_qp())
                .map(|solution| (solution.x, StepOutcome::Solved, solution.iterations))
                .map_err(QpFailure::from),
        }
    }

    /// `v̂ = v − ½ dt c` with `c = Σᵢ pᵢ (∂J/∂qᵢ) p` in task rows (the angular part projected
    /// onto the tool's x and y axes for `torch_axis`, as the task's rows are).
    fn fed_forward(
        &self,
        kinematics: &StepKinematics<'_>,
        hessian: &Hessian,
        previous: &JointVector,
        input: &StepInput<'_>,
    ) -> Vector6<f64> {
        let mut curvature = Vector6::zeros();
        for i in 0..self.limits.dof() {
            if previous[i] != 0.0 {
                curvature += hessian.slice(i) * previous * previous[i];
            }
        }
        if self.mode == TaskMode::TorchAxis {
            let tool = input.configuration.tool_pose();
            let axes = tool.rotation.matrix();
            let angular = curvature.fixed_rows::<3>(3).into_owned();
            curvature[3] = axes.column(0).dot(&angular);
            curvature[4] = axes.column(1).dot(&angular);
            curvature[5] = 0.0;
        }
        kinematics.velocity - curvature * (0.5 * input.dt)
    }

    /// Intersects `bounds` with the step cap `|qd_j| ≤ max_step / dt`, keeping the box
    /// non-empty (where acceleration bounds exclude 0, the cap yields to them).
    fn cap(&self, bounds: &mut RateBounds, dt: f64) {
        for j in 0..self.limits.dof() {
            let cap = self.step_cap[j] / dt;
            let (lower, upper) = (bounds.lower[j], bounds.upper[j]);
            bounds.upper[j] = upper.min(cap).max(lower);
            bounds.lower[j] = lower.max(-cap).min(bounds.upper[j]);
        }
    }

    /// Writes the program of this step without its secondary term.
    fn fill(
        &mut self,
        kinematics: &StepKinematics<'_>,
        velocity: &Vector6<f64>,
        bounds: &RateBounds,
        previous: &JointVector,
        rate_change_weight: f64,
        downhand: Option<&DownhandRow>,
    ) {
        let s = &self.settings;
        let program = &mut self.program;
        program.jacobian = kinematics.task.jacobian;
        program.tracking_weight = s.tracking_weight;
        program.target = *velocity;
        program.linear = previous * -rate_change_weight;
        program.diagonal = JointVector::zeros();
        for j in 0..program.dof {
            program.diagonal[j] = s.damping + rate_change_weight;
        }
        program.lower = bounds.lower;
        program.upper = bounds.upper;
        if let Some(row) = downhand {
            program.linear += row.pull;
        }
        program.downhand = downhand.copied();
    }

    /// The safe step when the QP fails: `c · J⁺v` with the largest `c ∈ [0, 1]` that keeps it
    /// inside the rate and position bounds (which always contain 0).
    fn fallback(&self, kinematics: &StepKinematics<'_>, input: &StepInput<'_>) -> JointVector {
        let bounds = self.limits.rate_bounds(input.configuration.q(), None, input.dt);
        let rate = pseudo_inverse(&kinematics.task.jacobian, self.cutoff) * kinematics.velocity;
        let mut scale: f64 = 1.0;
        for j in 0..self.limits.dof() {
            if rate[j] > bounds.upper[j] {
                scale = scale.min(bounds.upper[j] / rate[j]);
            } else if rate[j] < bounds.lower[j] {
                scale = scale.min(bounds.lower[j] / rate[j]);
            }
        }
        if rate.iter().all(|r| r.is_finite()) {
            rate * scale.max(0.0)
        } else {
            JointVector::zeros()
        }
    }

    /// The solver in use.
    pub fn solver(&self) -> QpSolverKind {
        self.settings.solver
    }
}

impl Controller for QpController {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Qp
    }

    fn label(&self) -> &'static str {
        match self.settings.solver {
            QpSolverKind::Clarabel => "qp",
            QpSolverKind::ActiveSet => "qp-active_set",
        }
    }

    fn step(&mut self, input: &StepInput<'_>) -> StepOutput {
        self.step_with(input, &SecondaryObjective::Manipulability)
    }
}
