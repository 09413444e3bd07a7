//! Controllers: one control step `q, desired pose → qd`, behind one trait.
//!
//! Every controller is handed the same [`StepInput`] and builds the same [`Task`] from it, so
//! the three differ only in how they turn the task velocity `v = dX/dt` into joint rates:
//!
//! | controller | rule | knows |
//! | --- | --- | --- |
//! | [`pinv`] | `qd = J⁺ v` (the paper's `dP = 0`) | nothing but the task |
//! | [`projection`] | `qd = J⁺ v + (I − J⁺J) k ∇w`, `k` by the paper's eq. 35 | rate limits |
//! | [`qp`] | one QP per step (see the crate docs) | rate, position and acceleration limits |
//! | [`global`] | the QP tracking a plan of the whole seam ([`crate::global`]) | as `qp` |
//!
//! A controller preallocates everything it needs; a step does not touch the heap (Clarabel's
//! internals aside; the QP's active-set solver allocates nothing).

pub mod global;
pub mod active_set;
pub mod box_qp;
pub mod clarabel_solver;
pub mod pinv;
pub mod projection;
pub mod qp;
mod qp_settings;

use std::fmt;

use nalgebra::Vector6;

use crate::downhand::Downhand;
use crate::error::Result;
use crate::kinematics::{Chain, Configuration, JointVector, Pose};
use crate::limits::JointLimitSet;
use crate::robot::Robot;
use crate::task::TaskMode;
use crate::task::Task;

pub use pinv::PinvController;
pub use projection::ProjectionController;
pub use qp::{QpController, QpFailure, QpSettings, QpSolverKind, SecondaryObjective};

/// The controllers there are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// Plain pseudo-inverse.
    Pinv,
    /// The paper's gradient projection with the gain rule of eq. 35.
    Projection,
    /// One QP per step (Clarabel or the active-set solver, as `[controller.qp] solver` says).
    Qp,
    /// The QP following a global plan of the self-motion over the whole seam.
    Global,
}

impl ControllerKind {
    /// The step-by-step controllers, in the order reports list them (`global`, which plans
    /// the whole seam first and costs seconds, is run on request).
    pub const ALL: [Self; 3] = [Self::Pinv, Self::Projection, Self::Qp];

    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pinv => "pinv",
            Self::Projection => "projection",
            Self::Qp => "qp",
            Self::Global => "global",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Default relative singular-value cutoff of the pseudo-inverse.
pub const DEFAULT_PSEUDO_INVERSE_CUTOFF: f64 = 1e-10;

/// A Jacobian counts as singular when `σ_min ≤ SINGULAR_TOLERANCE · σ_max`: the default
/// pseudo-inverse cutoff, below which `pinv` and `projection` drop a direction.
pub const SINGULAR_TOLERANCE: f64 = DEFAULT_PSEUDO_INVERSE_CUTOFF;

/// `[controller]`: the settings of every controller; each field has a default.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    /// Singular values below this fraction of the largest are treated as zero in `J⁺`
    /// (pinv, projection and the QP's fallback). Default 1e-10.
    pub pseudo_inverse_cutoff: f64,
    /// `[controller.projection]`.
    pub projection: ProjectionSettings,
    /// `[controller.qp]`.
    pub qp: QpSettings,
    /// `[controller.global]`.
    pub global: global::GlobalSettings,
    /// The `[downhand]` section (a section of its own in the file, filled in when the problem
    /// is validated): the QP's bound on the torch's angle to gravity. `None` without one.
    #[serde(skip)]
    pub downhand: Option<Downhand>,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            pseudo_inverse_cutoff: DEFAULT_PSEUDO_INVERSE_CUTOFF,
            projection: ProjectionSettings::default(),
            qp: QpSettings::default(),
            global: global::GlobalSettings::default(),
            downhand: None,
        }
    }
}

/// `[controller.projection]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProjectionSettings {
    /// Upper bound on the gain `k` of eq. 35 (rad²/(s·length³) for the paper's chain); none
    /// by default, so `k` is as large as the rate limits allow.
    pub gain_cap: Option<f64>,
}

/// Everything a controller needs for one step.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// The chain.
    pub chain: &'a Chain,
    /// Frames and Jacobian of `chain` at the joint vector now (its [`Configuration::q`], rad /
    /// length unit, padded): computed once per step by the caller, who also records from it.
    pub configuration: &'a Configuration,
    /// The rate commanded in the previous step (zero at the first step).
    pub previous_rate: &'a JointVector,
    /// The seam pose to reach at the end of this step.
    pub desired: &'a Pose,
    /// The control period (s).
    pub dt: f64,
}

/// How a step's command was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// A closed form (pinv, projection).
    Exact,
    /// The QP was solved to full accuracy.
    Solved,
    /// The QP was solved to Clarabel's reduced accuracy; its solution was used.
    AlmostSolved,
    /// The QP failed; a safe step was used instead (the pseudo-inverse step scaled into the
    /// rate and position bounds).
    Fallback(QpFailure),
}

/// The outcome of a step and what it had to give up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepStatus {
    /// How the command was obtained.
    pub outcome: StepOutcome,
    /// The acceleration bound was dropped for at least one joint (it could not be met
    /// together with the rate and position bounds).
    pub acceleration_relaxed: bool,
    /// Projection only: `J⁺ v` alone exceeds a rate limit, so `k = 0` and the step exceeds it.
    pub task_exceeds_rate_limit: bool,
    /// The 6×n Jacobian at the step's configuration is singular
    /// (`σ_min ≤ `[`SINGULAR_TOLERANCE`]` · σ_max`): `pinv` and `projection`
    /// dropped the lost direction, the QP relied on its damping. Set by the planner.
    pub singular: bool,
}

impl StepStatus {
    /// A closed-form step with nothing given up.
    pub fn exact() -> Self {
        Self {
            outcome: StepOutcome::Exact,
            acceleration_relaxed: false,
            task_exceeds_rate_limit: false,
            singular: false,
        }
    }
}

impl fmt::Display for StepStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.outcome {
            StepOutcome::Exact => f.write_str("exact")?,
            StepOutcome::Solved => f.write_str("solved")?,
            StepOutcome::AlmostSolved => f.write_str("almost_solved")?,
            StepOutcome::Fallback(failure) => write!(f, "fallback_{}", failure.name())?,
        }
        if self.acceleration_relaxed {
            f.write_str("+acceleration_relaxed")?;
        }
        if self.task_exceeds_rate_limit {
            f.write_str("+task_exceeds_rate_limit")?;
        }
        if self.singular {
            f.write_str("+singular")?;
        }
        Ok(())
    }
}

/// What a step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// The commanded joint rate (rad/s / length unit/s, padded).
    pub rate: JointVector,
    /// How it was obtained.
    pub status: StepStatus,
    /// Solver iterations (0 for closed forms).
    pub iterations: u32,
    /// `‖v − J_task qd‖`, the part of the task velocity not achieved (length unit/s and rad/s
    /// mixed, as the task rows are); for the QP, `v` is its feed-forward-corrected `v̂`.
    pub task_residual: f64,
}

/// One control step: joint rates from the state and the next seam pose.
pub trait Controller {
    /// Which controller this is.
    fn kind(&self) -> ControllerKind;
    /// The name reports list it under: the kind's name, and the solver when the QP runs on a
    /// solver other than the default (`qp-active_set`).
    fn label(&self) -> &'static str {
        self.kind().name()
    }
    /// Computes the rate for one step from the kinematics in `input.configuration` (the task,
    /// gradient and solve are the controller's).
    fn step(&mut self, input: &StepInput<'_>) -> StepOutput;
}

/// The kinematics and task of one step, shared by every controller.
pub(crate) struct StepKinematics<'a> {
    /// Frames and Jacobian at `q`.
    pub configuration: &'a Configuration,
    /// The task at `q`.
    pub task: Task,
    /// The task velocity `dX/dt` (padded to 6).
    pub velocity: Vector6<f64>,
}

impl<'a> StepKinematics<'a> {
    pub(crate) fn new(mode: TaskMode, input: &StepInput<'a>) -> Self {
        let configuration = input.configuration;
        let task = Task::new(mode, configuration, input.desired);
        let velocity = task.error / input.dt;
        Self {
            configuration,
            task,
            velocity,
        }
    }
}

/// `‖v − J qd‖` over the first `dimension` rows.
pub(crate) fn task_residual(task: &Task, velocity: &Vector6<f64>, rate: &JointVector) -> f64 {
    let achieved = task.jacobian * rate;
    (velocity - achieved).rows(0, task.dimension).norm()
}

/// The controller `kind` for `robot` with `settings`, following a seam in task `mode`.
pub fn build_controller(
    kind: ControllerKind,
    robot: &Robot,
    mode: TaskMode,
    settings: &ControllerSettings,
) -> Result<Box<dyn Controller>> {
    let limits = JointLimitSet::new(robot, &settings.qp.damper());
    Ok(match kind {
        ControllerKind::Pinv => Box::new(PinvController::new(mode, settings.pseudo_inverse_cutoff)),
        ControllerKind::Projection => Box::new(ProjectionController::new(
            mode,
            settings.pseudo_inverse_cutoff,
            settings.projection.gain_cap,
            *limits.velocity(),
            robot.dof(),
        )),
        ControllerKind::Qp => Box::new(QpController::new(mode, settings, limits)?),
        ControllerKind::Global => {
            return Err(crate::error::Error::InvalidInput {
                what: String::from("the global controller"),
                reason: String::from("it plans the whole seam first: run it through the pipeline (pipeline::run_controller, which calls global::plan_global)"),
            });
        }
    })
}
