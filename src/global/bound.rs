//! The bracket on the best achievable min w for a problem's start rule, refined by halving the
//! grid until it is tight enough or a budget runs out.
//!
//! Budgets: each halving roughly doubles the samples (more where the band of reachable tilts
//! is narrow at the start), so the next grid is run only when twice the last grid's time fits
//! in what is left of [`BoundSettings::time_budget_s`] and twice its memory within
//! [`BoundSettings::memory_budget_mb`]; [`StopReason`] says which ended the refinement.
//!
//! **The torch-axis task.** With `task = "torch_axis"` the rotation about the torch axis is
//! free too, and the self-motion is two-dimensional (tilt × roll about the approach axis). The
//! same programme would need a second sample axis (the roll, solved by rotating the target
//! frame about its approach axis before the closed form), so that a layer is a 2-D grid of
//! rows; edges then span a 2-D window, the slack needs slopes along both axes, and a layer's
//! size is the square of today's (about 10⁷ samples per step at 1/16°), which calls for a
//! coarse roll grid refined only around the reachable band. Not done: the bound refuses such
//! a seam.

use std::time::Instant;

use serde::Serialize;

use super::layer::Sampler;
use super::programme::{GridPath, StartSamples, solve_grid};
use crate::error::{Error, Result};
use crate::ik::TILT_JOINT;
use crate::run_problem::{RunProblem, StartRule};
use crate::task::TaskMode;

/// How the bound refines its grid, and the budgets that stop it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoundSettings {
    /// The first grid's tilt step (deg). Default 0.5.
    pub initial_grid_deg: f64,
    /// The finest grid tried (deg). Default 1/64.
    pub finest_grid_deg: f64,
    /// Stop once `(upper − lower) / upper` is at most this. Default 0.005.
    pub tolerance: f64,
    /// Wall time for all grids (s). Default 120.
    pub time_budget_s: f64,
    /// Memory for one grid's back-pointers and frontier (MB). Default 4000.
    pub memory_budget_mb: f64,
}

impl Default for BoundSettings {
    fn default() -> Self {
        Self { initial_grid_deg: crate::controller::global::INITIAL_GRID_DEG, finest_grid_deg: 1.0 / 64.0, tolerance: 0.005, time_budget_s: 120.0, memory_budget_mb: 4000.0 }
    }
}

impl BoundSettings {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, reason: &str| Err(Error::InvalidInput { what: format!("bound.{field}"), reason: reason.into() });
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.initial_grid_deg) || self.initial_grid_deg > 10.0 {
            return bad("initial_grid_deg", "must be in (0, 10] deg");
        }
        if !positive(self.finest_grid_deg) || self.finest_grid_deg > self.initial_grid_deg {
            return bad("finest_grid_deg", "must be positive and at most initial_grid_deg");
        }
        if !positive(self.tolerance) {
            return bad("tolerance", "must be positive");
        }
        if !positive(self.time_budget_s) {
            return bad("time_budget_s", "must be positive");
        }
        if !positive(self.memory_budget_mb) {
            return bad("memory_budget_mb", "must be positive");
        }
        Ok(())
    }
}

/// The start rule the bound is for.
#[derive(Debug, Clone, PartialEq)]
pub enum BoundStart {
    /// The problem's given configuration (rad, padded).
    Given(crate::kinematics::JointVector),
    /// Any solution at this start tilt (rad): every branch (or point of a family).
    Tilt(f64),
    /// Any start tilt.
    AnyTilt,
}

impl BoundStart {
    /// The bound's start for a problem's start rule: a given configuration stays given; a tilt
    /// with a choice rule becomes "any solution at that tilt"; `tilt = "any"` any tilt.
    pub fn of(rule: &StartRule) -> Self {
        match rule {
            StartRule::Joints(q) => Self::Given(*q),
            StartRule::InverseKinematics { tilt, .. } | StartRule::BestRun { tilt, .. } => Self::Tilt(*tilt),
            StartRule::AnyTilt { .. } => Self::AnyTilt,
        }
    }

    /// What the rule says, for reports.
    pub fn describe(&self) -> String {
        match self {
            Self::Given(_) => "the given start configuration".into(),
            Self::Tilt(tilt) => format!("start tilt {:.4} deg, any branch", tilt.to_degrees()),
            Self::AnyTilt => "any start tilt and branch".into(),
        }
    }

    fn samples(&self) -> StartSamples {
        match self {
            Self::Given(q) => StartSamples::Joints(*q),
            Self::Tilt(tilt) => StartSamples::Tilt(*tilt),
            Self::AnyTilt => StartSamples::AnyTilt,
        }
    }
}

/// Why the refinement stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The bracket is within the tolerance.
    Tolerance,
    /// The next grid would not fit in the time budget.
    TimeBudget,
    /// The next grid would not fit in the memory budget.
    MemoryBudget,
    /// The finest grid has been run.
    FinestGrid,
}

impl StopReason {
    /// A phrase for the text output.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Tolerance => "the bracket is within the tolerance",
            Self::TimeBudget => "the next grid would exceed the time budget",
            Self::MemoryBudget => "the next grid would exceed the memory budget",
            Self::FinestGrid => "the finest grid has been run",
        }
    }
}

/// One grid's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GridResult {
    /// Tilt step (deg).
    pub grid_deg: f64,
    /// Best feasible grid path's min w (length³).
    pub lower: f64,
    /// The relaxed programme's optimum (length³).
    pub upper_programme: f64,
    /// The worst step's best w (length³).
    pub upper_worst_step: f64,
    /// Samples over all steps.
    pub samples: usize,
    /// Back-pointers, rows and frontier (MB).
    pub memory_mb: f64,
    /// Wall time (s).
    pub seconds: f64,
}

/// The bracket and where it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundReport {
    /// The start rule, in words.
    pub start_rule: String,
    /// Best feasible min w found (length³).
    pub lower: f64,
    /// Upper bound (length³): the tighter of the relaxed programme and the worst step's best w.
    pub upper: f64,
    /// Which bound gave `upper`: `programme` or `worst_step`.
    pub upper_source: &'static str,
    /// Every grid run, coarsest first.
    pub grids: Vec<GridResult>,
    /// Why the refinement stopped.
    pub stopped: StopReason,
    /// The finest grid's best path.
    pub path: GridPath,
    /// Wall time of all grids (s).
    pub seconds: f64,
}

impl BoundReport {
    /// `(upper − lower) / upper`.
    pub fn relative_gap(&self) -> f64 {
        (self.upper - self.lower) / self.upper
    }
}

/// The bracket on the best achievable min w of `problem` from its start rule (or from
/// `start`, when given), refined by `settings`.
///
/// Fails when its task is not `pose`, when the closed
/// form does not apply to its chain, and when no grid path follows the seam.
pub fn best_possible(problem: &RunProblem, start: Option<BoundStart>, settings: &BoundSettings) -> Result<BoundReport> {
    best_possible_with(problem, start, settings, &mut |_| {})
}

/// [`best_possible`], calling `on_grid` after each grid.
pub fn best_possible_with(
    problem: &RunProblem,
    start: Option<BoundStart>,
    settings: &BoundSettings,
    on_grid: &mut dyn FnMut(&GridResult),
) -> Result<BoundReport> {
    settings.validate()?;
    let file = problem.file.clone();
    let invalid = |field: &str, reason: &str| Error::InvalidField { file: file.clone(), field: field.into(), reason: reason.into() };
    let seam = &problem.seam;
    if seam.task() != TaskMode::Pose {
        return Err(invalid("seam.task", "the bound handles the pose task only (torch_axis has a two-dimensional self-motion)"));
    }
    let start = match start {
        Some(start) => start,
        None => BoundStart::of(&problem.start_rule),
    };
    let tilt = &problem.robot.joints[TILT_JOINT].limits;
    let began = Instant::now();
    let mut grids = Vec::new();
    let mut grid_deg = settings.initial_grid_deg;
    let (path, stopped) = loop {
        let step = grid_deg.to_radians();
        let sampler = Sampler::new(&problem.robot, seam.dt(), step)?;
        // A coarser grid's path is on this grid too, so its min w prunes this one.
        let achieved = grids.iter().map(|g: &GridResult| g.lower).fold(f64::NEG_INFINITY, f64::max);
        let path = solve_grid(&sampler, seam, &start.samples(), step, (tilt.min, tilt.max), achieved)?;
        let result = GridResult {
            grid_deg,
            lower: path.lower,
            upper_programme: path.upper_programme,
            upper_worst_step: path.upper_worst_step,
            samples: path.samples,
            memory_mb: path.memory_bytes as f64 / 1e6,
            seconds: path.seconds,
        };
        on_grid(&result);
        grids.push(result);
        let upper = path.upper_programme.min(path.upper_worst_step);
        let left = settings.time_budget_s - began.elapsed().as_secs_f64();
        let stop = if (upper - path.lower) <= settings.tolerance * upper {
            Some(StopReason::Tolerance)
        } else if grid_deg / 2.0 < settings.finest_grid_deg * (1.0 - 1e-9) {
            Some(StopReason::FinestGrid)
        } else if 2.2 * path.seconds > left {
            Some(StopReason::TimeBudget)
        } else if 2.0 * result.memory_mb > settings.memory_budget_mb {
            Some(StopReason::MemoryBudget)
        } else {
            None
        };
        if let Some(reason) = stop {
            break (path, reason);
        }
        grid_deg /= 2.0;
    };
    // Every grid's bounds hold; the finest grid's path is the best (its grid contains the
    // coarser ones), the tightest upper bound may come from any grid.
    let programme = grids.iter().map(|g| g.upper_programme).fold(f64::INFINITY, f64::min);
    let worst_step = grids.iter().map(|g| g.upper_worst_step).fold(f64::INFINITY, f64::min);
    let (upper, upper_source) =
        if worst_step < programme { (worst_step, "worst_step") } else { (programme, "programme") };
    Ok(BoundReport {
        start_rule: start.describe(),
        lower: path.lower,
        upper: upper.max(path.lower),
        upper_source,
        grids,
        stopped,
        path,
        seconds: began.elapsed().as_secs_f64(),
    })
}
