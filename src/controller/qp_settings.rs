//! `[controller.qp]` as plain data: the QP's settings, its solver choice, and why a step's QP
//! gave no usable solution. Read by the QP controller ([`super::qp`]) and by its Clarabel
//! backend ([`super::clarabel_solver`]), neither of which the other's data depends on.

use super::active_set::ActiveSetFailure;
use crate::checks::{SettingFault, fraction, nonnegative, positive, setting};
use crate::limits::VelocityDamper;

/// Which solver the QP controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpSolverKind {
    /// Clarabel's interior-point method (the default).
    #[default]
    Clarabel,
    /// The exact primal active-set method of [`super::active_set`], warm-started.
    ActiveSet,
}

impl QpSolverKind {
    /// The name used in problem files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Clarabel => "clarabel",
            Self::ActiveSet => "active_set",
        }
    }
}

/// `[controller.qp]`: the QP's weights, the velocity damper, the step cap, and the solver.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QpSettings {
    /// The solver. Default `clarabel`.
    pub solver: QpSolverKind,
    /// `w_t`, weight of the tracking term `‖J qd − v̂‖²` (s²/length², s²/rad²). Default 1e4.
    pub tracking_weight: f64,
    /// `α`, weight of the manipulability ascent `−∇wᵀqd` (s/length³). Default 6e-5.
    pub manipulability_gain: f64,
    /// `λ`, damping of `‖qd‖²` (s²/rad²). Default 1e-3.
    pub damping: f64,
    /// `μ`, weight of the rate change `‖qd − qd_prev‖²` (s²/rad²). Default 3e-2.
    pub rate_change_weight: f64,
    /// Correct the task velocity by the second-order term of the previous rate. Default true.
    pub feed_forward: bool,
    /// No joint moves more than this in one control step (deg; length unit for prismatic
    /// joints): a trust region for the linearisation when the rate limits are wide. Default 1.
    pub max_step_deg: f64,
    /// Velocity damper: inside this distance from a position limit the approach rate is
    /// throttled (deg; length unit for prismatic joints). Default 10.
    pub influence_distance_deg: f64,
    /// Velocity damper: the joint stops this far from a position limit (deg; length unit for
    /// prismatic joints). Default 0.5.
    pub safety_distance_deg: f64,
    /// Bound each step's rate change by the acceleration limits (`|qd − qd_prev| ≤ a dt`).
    /// Default false.
    pub acceleration_limits: bool,
    /// Iteration limit of either solver. Default 50.
    pub max_iterations: u32,
    /// Clarabel's absolute duality gap tolerance (in the program's cost units) and its
    /// feasibility tolerance. Default 3e-5: 4 interior-point iterations on most steps of the
    /// shipped problems (example 2 from its best_run start: 348 of 400 steps, where 1e-5 takes 5
    /// on 267 of them), min w within 0.01 in³ of 1e-5's (1e-4: 3–4 iterations, but 1.1 in³ lost
    /// on example 2; 1e-8: 5–6 iterations). The active-set solver is exact whatever this is.
    pub tolerance: f64,
    /// Clarabel's equilibration of the program's data. Default false: it is computed once,
    /// from the first step's data, and with it the box QP takes 6 iterations instead of 4.
    pub equilibration: bool,
    /// Clarabel's iterative refinement of every KKT solve. Default false (on: +30 % solve
    /// time, 4 iterations all the same).
    pub iterative_refinement: bool,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            solver: QpSolverKind::Clarabel,
            tracking_weight: 1e4,
            manipulability_gain: 6e-5,
            damping: 1e-3,
            rate_change_weight: 3e-2,
            feed_forward: true,
            max_step_deg: 1.0,
            influence_distance_deg: VelocityDamper::default().influence_distance_deg,
            safety_distance_deg: VelocityDamper::default().safety_distance_deg,
            acceleration_limits: false,
            max_iterations: 50,
            tolerance: 3e-5,
            equilibration: false,
            iterative_refinement: false,
        }
    }
}

/// Largest weight or gain accepted.
const MAX_WEIGHT: f64 = 1e12;
/// Largest damper distance and step cap accepted (deg): ten turns.
const MAX_DISTANCE_DEG: f64 = 3600.0;

impl QpSettings {
    /// Checks every field, naming the first bad one (`damping`, ...): the one check of these
    /// settings, which the problem file's `[controller.qp]` and [`super::QpController::new`]
    /// both apply.
    pub fn check(&self) -> Result<(), SettingFault> {
        setting("tracking_weight", self.tracking_weight, |v| positive(v, MAX_WEIGHT))?;
        setting("damping", self.damping, |v| positive(v, MAX_WEIGHT))?;
        setting("manipulability_gain", self.manipulability_gain, |v| nonnegative(v, MAX_WEIGHT))?;
        setting("rate_change_weight", self.rate_change_weight, |v| nonnegative(v, MAX_WEIGHT))?;
        setting("max_step_deg", self.max_step_deg, |v| positive(v, MAX_DISTANCE_DEG))?;
        let safety = setting("safety_distance_deg", self.safety_distance_deg, |v| nonnegative(v, MAX_DISTANCE_DEG))?;
        let influence =
            setting("influence_distance_deg", self.influence_distance_deg, |v| positive(v, MAX_DISTANCE_DEG))?;
        if influence <= safety {
            return Err(SettingFault::new(
                "influence_distance_deg",
                influence,
                format!("{influence} must be above safety_distance_deg {safety}"),
            ));
        }
        if self.max_iterations == 0 {
            return Err(SettingFault::new("max_iterations", 0.0, "must be at least 1"));
        }
        setting("tolerance", self.tolerance, fraction)?;
        Ok(())
    }

    /// The velocity damper these settings describe.
    pub fn damper(&self) -> VelocityDamper {
        VelocityDamper {
            influence_distance_deg: self.influence_distance_deg,
            safety_distance_deg: self.safety_distance_deg,
        }
    }
}

/// Why a step's QP gave no usable solution: one variant per Clarabel status that is not a
/// solution, the active-set solver's failures, and setup and data-update failures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpFailure {
    /// The solver reported the problem primal infeasible (cannot happen in exact arithmetic:
    /// the box is never empty).
    PrimalInfeasible,
    /// Primal infeasible at reduced accuracy.
    AlmostPrimalInfeasible,
    /// The solver reported the problem dual infeasible (unbounded; cannot happen with λ > 0).
    DualInfeasible,
    /// Dual infeasible at reduced accuracy.
    AlmostDualInfeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// The time limit was reached.
    MaxTime,
    /// The solver hit a numerical error.
    NumericalError,
    /// The solver stopped making progress.
    InsufficientProgress,
    /// A callback stopped the solver (none is installed).
    CallbackTerminated,
    /// The solver did not run.
    Unsolved,
    /// The solution contained a non-finite value (or, for the active-set solver, the program).
    NonFiniteSolution,
    /// Active set: the Hessian on the free variables was not numerically positive definite.
    NotPositiveDefinite,
    /// The solver could not be built or its data not updated.
    Setup,
}

impl QpFailure {
    /// The name used in the CSV's status column (`fallback_<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Self::PrimalInfeasible => "primal_infeasible",
            Self::AlmostPrimalInfeasible => "almost_primal_infeasible",
            Self::DualInfeasible => "dual_infeasible",
            Self::AlmostDualInfeasible => "almost_dual_infeasible",
            Self::MaxIterations => "max_iterations",
            Self::MaxTime => "max_time",
            Self::NumericalError => "numerical_error",
            Self::InsufficientProgress => "insufficient_progress",
            Self::CallbackTerminated => "callback_terminated",
            Self::Unsolved => "unsolved",
            Self::NonFiniteSolution => "non_finite_solution",
            Self::NotPositiveDefinite => "not_positive_definite",
            Self::Setup => "setup",
        }
    }
}

impl From<ActiveSetFailure> for QpFailure {
    fn from(failure: ActiveSetFailure) -> Self {
        match failure {
            ActiveSetFailure::MaxIterations => Self::MaxIterations,
            ActiveSetFailure::NotPositiveDefinite => Self::NotPositiveDefinite,
            ActiveSetFailure::NonFinite => Self::NonFiniteSolution,
        }
    }
}

