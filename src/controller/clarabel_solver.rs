//! The program [`TrackingQp`] handed to Clarabel, its data updated in place between steps.
//!
//! Clarabel gets the dense box QP of [`TrackingQp::box_qp`] over the `n` rates: in its form
//! `min ½xᵀPx + qᵀx, Ax + z = b, z ∈ K`, `P = H = w_t JᵀJ + diag(d)` (upper triangle, every
//! entry stored), `q = g = c − w_t Jᵀv̂`, `A = [I_n; −I_n]`, `b = [u; −l]`, `K = R₊^{2n}`. This
//! is measured faster than handing it the tracking error as a slack variable (`n + m`
//! variables, `m` more equality rows: a KKT system of `3n + 2m` rows instead of `3n`) and, at
//! the same iteration count, more accurate. The box QP's objective carries a large constant
//! (`−½ w_t ‖v̂‖²` is dropped), so a relative gap says nothing about the rates: Clarabel stops
//! on the absolute gap (`tolerance`, in cost units) and the feasibility residuals alone, its
//! relative gap tolerance set to [`RELATIVE_GAP_TOLERANCE`]. The solver is built at the first
//! solve, with presolve off and structural zeros kept; every later solve overwrites the values
//! of `P`, `q` and `b` (`A` never changes).
//!
//! With `[downhand]` (`downhand = true` at construction) there is one more variable, the
//! bound's slack `σ ≥ 0` (rad/s, last in `x`, linear cost [`BOUND_PENALTY`], no quadratic
//! one), and two more rows at the end of the nonnegative cone: `∇θᵀ qd − σ ≤ (θ_max − θ)/dt`
//! and `−σ ≤ 0`; `A`'s entries `∇θ` then change with every step.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus, SupportedConeT,
};

use super::box_qp::{BoxQp, TrackingQp};
use super::qp_settings::{QpFailure, QpSettings};
use super::StepOutcome;
use crate::downhand::BOUND_PENALTY;
use crate::error::{Error, Result};
use crate::kinematics::JointVector;

/// Clarabel's relative duality gap tolerance: small enough never to be what stops it (the box
/// QP's objective value is dominated by a constant, see the module docs).
pub const RELATIVE_GAP_TOLERANCE: f64 = 1e-14;

/// The factor on the objective handed to Clarabel (`P` and `q` times this; the absolute gap
/// tolerance too, so that `tolerance` stays in the program's cost units). Clarabel's
/// homogeneous embedding and regularisation are not scale-invariant: on the shipped problems
/// 100 takes 4 interior-point iterations where 1 takes 5 and 0.01 six, for the same accuracy
/// of the rates (measured against the active-set optimum: within 1.5e-2 of the rate limits at
/// worst, 1.7e-2 unscaled).
pub const COST_SCALE: f64 = 1e2;

/// Clarabel and the program's data in its format.
pub struct ClarabelSolver {
    settings: DefaultSettings<f64>,
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    solver: Option<DefaultSolver<f64>>,
    /// Whether the program has the downhand row and slack.
    downhand: bool,
}

impl std::fmt::Debug for ClarabelSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelSolver")
            .field("solver_built", &self.solver.is_some())
            .finish_non_exhaustive()
    }
}

impl ClarabelSolver {
    /// A solver for programs of `dof` joints (any task dimension), with the downhand row and
    /// its slack when `downhand`, and the Clarabel settings of `settings`.
    pub fn new(dof: usize, downhand: bool, settings: &QpSettings) -> Result<Self> {
        Ok(Self::with_clarabel_settings(dof, downhand, clarabel_settings(settings)?))
    }

    /// The same with Clarabel's own settings, every one of them (for a reference solve). The
    /// program handed to Clarabel has its cost scaled by [`COST_SCALE`], so an absolute gap
    /// tolerance is in those units; presolve must be off and structural zeros kept, or the first
    /// data update fails ([`QpFailure::Setup`]).
    pub fn with_clarabel_settings(dof: usize, downhand: bool, settings: DefaultSettings<f64>) -> Self {
        let (n, extra) = (dof, usize::from(downhand));
        Self {
            settings,
            p: upper_triangle(n, extra),
            a: constraint_pattern(n, extra),
            q: vec![0.0; n + extra],
            b: vec![0.0; 2 * n + 2 * extra],
            cones: vec![NonnegativeConeT(2 * n + 2 * extra)],
            solver: None,
            downhand,
        }
    }

    /// Solves `qp`: the rate (clamped into the box, which only removes solver round-off), the
    /// outcome and Clarabel's iteration count, or why there is no solution.
    pub fn solve(&mut self, qp: &TrackingQp) -> std::result::Result<(JointVector, StepOutcome, u32), QpFailure> {
        let n = qp.dof;
        let BoxQp { hessian, linear, lower, upper, .. } = qp.box_qp();
        let mut entry = 0;
        for j in 0..n {
            for i in 0..=j {
                self.p.nzval[entry] = COST_SCALE * hessian[(i, j)];
                entry += 1;
            }
            self.q[j] = COST_SCALE * linear[j];
            self.b[j] = upper[j];
            self.b[n + j] = -lower[j];
        }
        if self.downhand {
            // A program without a row (none configured for this step) leaves the row slack.
            let (gradient, bound) = qp.downhand.map_or((JointVector::zeros(), 0.0), |row| (row.gradient, row.bound));
            for j in 0..n {
                self.a.nzval[3 * j + 2] = gradient[j];
            }
            self.q[n] = COST_SCALE * BOUND_PENALTY;
            self.b[2 * n] = bound;
            self.b[2 * n + 1] = 0.0;
        }
        let solver = match &mut self.solver {
            Some(solver) => {
                let updated = solver
                    .update_P(&self.p.nzval)
                    .and_then(|()| if self.downhand { solver.update_A(&self.a.nzval) } else { Ok(()) })
                    .and_then(|()| solver.update_q(&self.q))
                    .and_then(|()| solver.update_b(&self.b));
                updated.map_err(|_| QpFailure::Setup)?;
                solver
            }
            None => {
                let solver = DefaultSolver::new(
                    &self.p,
                    &self.q,
                    &self.a,
                    &self.b,
                    &self.cones,
                    self.settings.clone(),
                )
                .map_err(|_| QpFailure::Setup)?;
                self.solver.insert(solver)
            }
        };
        solver.solve();
        let outcome = outcome_of(solver.solution.status)?;
        let x = &solver.solution.x;
        let mut rate = JointVector::zeros();
        for j in 0..n {
            if !x[j].is_finite() {
                return Err(QpFailure::NonFiniteSolution);
            }
            rate[j] = x[j].clamp(lower[j], upper[j]);
        }
        Ok((rate, outcome, solver.solution.iterations))
    }
}

/// Clarabel's settings from the `[controller.qp]` ones.
fn clarabel_settings(settings: &QpSettings) -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(settings.max_iterations)
        .tol_gap_abs(settings.tolerance * COST_SCALE)
        .tol_gap_rel(RELATIVE_GAP_TOLERANCE)
        .tol_feas(settings.tolerance)
        .equilibrate_enable(settings.equilibration)
        .iterative_refinement_enable(settings.iterative_refinement)
        .build()
        .map_err(|e| Error::SolverSetup {
            reason: e.to_string(),
        })
}

/// A solution to use, or why there is none.
fn outcome_of(status: SolverStatus) -> std::result::Result<StepOutcome, QpFailure> {
    match status {
        SolverStatus::Solved => Ok(StepOutcome::Solved),
        SolverStatus::AlmostSolved => Ok(StepOutcome::AlmostSolved),
        SolverStatus::PrimalInfeasible => Err(QpFailure::PrimalInfeasible),
        SolverStatus::AlmostPrimalInfeasible => Err(QpFailure::AlmostPrimalInfeasible),
        SolverStatus::DualInfeasible => Err(QpFailure::DualInfeasible),
        SolverStatus::AlmostDualInfeasible => Err(QpFailure::AlmostDualInfeasible),
        SolverStatus::MaxIterations => Err(QpFailure::MaxIterations),
        SolverStatus::MaxTime => Err(QpFailure::MaxTime),
        SolverStatus::NumericalError => Err(QpFailure::NumericalError),
        SolverStatus::InsufficientProgress => Err(QpFailure::InsufficientProgress),
        SolverStatus::CallbackTerminated => Err(QpFailure::CallbackTerminated),
        SolverStatus::Unsolved => Err(QpFailure::Unsolved),
    }
}

/// The pattern of `P`: the upper triangle of the first `n` columns, every entry stored
/// (values 0 for now), and `extra` empty columns (the downhand slack has no quadratic cost).
fn upper_triangle(n: usize, extra: usize) -> CscMatrix<f64> {
    let size = n + extra;
    let mut colptr = Vec::with_capacity(size + 1);
    let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
    for j in 0..n {
        colptr.push(rowval.len());
        rowval.extend(0..=j);
    }
    colptr.extend(std::iter::repeat_n(rowval.len(), extra + 1));
    let entries = rowval.len();
    CscMatrix::new(size, size, colptr, rowval, vec![0.0; entries])
}

/// The pattern of `A = [I_n; −I_n]` (2n × n), values filled in. Column `j` holds rows `j` (+1)
/// and `n + j` (−1). With `extra = 1` (downhand) there is one more column, `σ`, and two more
/// rows: column `j` also holds row `2n` (`∇θ_j`, 0 for now; entry `3j + 2`), column `n` rows
/// `2n` and `2n + 1` (−1 each).
fn constraint_pattern(n: usize, extra: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + extra + 1);
    let mut rowval = Vec::with_capacity(n * (2 + extra) + 2 * extra);
    let mut nzval = Vec::with_capacity(n * (2 + extra) + 2 * extra);
    for j in 0..n {
        colptr.push(rowval.len());
        rowval.extend([j, n + j]);
        nzval.extend([1.0, -1.0]);
        rowval.extend(std::iter::repeat_n(2 * n, extra));
        nzval.extend(std::iter::repeat_n(0.0, extra));
    }
    if extra == 1 {
        colptr.push(rowval.len());
        rowval.extend([2 * n, 2 * n + 1]);
        nzval.extend([-1.0, -1.0]);
    }
    colptr.push(rowval.len());
    CscMatrix::new(2 * n + 2 * extra, n + extra, colptr, rowval, nzval)
}
