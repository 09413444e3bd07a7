//! The whole data flow for one controller: run problem → start → planner → raw trajectory →
//! smoother → smoothing metrics, behind one entry point, [`run_controller`]. `run`, `compare`
//! and the library's [`plan`] all go through here, so that what they write is computed the
//! same way.

use std::borrow::Cow;

use crate::controller::{ControllerKind, build_controller};
use crate::error::{Error, Result, RunFailure};
use crate::kinematics::JointVector;
use crate::planner::follow_seam;
use crate::problem::Problem;
use crate::robot::JointLimits;
use crate::run_problem::RunProblem;
use crate::smoothing::{Smoother, smoothing_metrics};
use crate::start_rule::{CandidateSmoothing, StartSelection, select_start};
use crate::trajectory::{ControllerRun, SmoothedRun, Trajectory};

/// What a run is doing, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// A `best_run` start is being chosen: the seam is planned from every candidate.
    ChoosingStart,
    /// Control step `k` (of `0..=` the seam's step count) has been recorded.
    Step(usize),
    /// Planning is done and smoothing has begun.
    Smoothing,
}

/// How [`run_controller`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    /// Smooth the raw trajectory (with the problem's `[smoothing]` settings).
    pub smooth: bool,
    /// Which candidates of a `best_run` start to smooth: the ties (all the choice needs) or
    /// every one (for a table of the alternatives).
    pub candidates: CandidateSmoothing,
}

impl RunOptions {
    /// Smoothed, a `best_run` start smoothing only its ties: what `run` does.
    pub const SMOOTHED: Self = Self { smooth: true, candidates: CandidateSmoothing::TiesOnly };
    /// Raw only.
    pub const RAW: Self = Self { smooth: false, candidates: CandidateSmoothing::TiesOnly };
}

/// One controller's run of a problem.
#[derive(Debug)]
pub struct RunOutcome {
    /// The raw trajectory (cut at the failing step when the run failed), smoothed unless
    /// smoothing was skipped or failed.
    pub run: ControllerRun,
    /// For a `best_run` start: every candidate's run and the choice.
    pub selection: Option<StartSelection>,
    /// Why the run failed, if it did: part-way along the seam ([`ControllerRun::failure`] says
    /// where; nothing smoothed), or while smoothing (the raw trajectory is complete). Names the
    /// file and the controller.
    pub error: Option<Error>,
}

/// Runs controller `kind` on `problem`: chooses a `best_run` start, follows the seam (the
/// `global` controller plans the whole seam first), marks the `[downhand]` angles, and smooths
/// when `options.smooth` is set, reporting each [`Stage`] to `observer`. Fails only on bad
/// input (controller settings the solver refuses, a `best_run` rule no candidate of which
/// follows the seam, a missing acceleration or jerk limit for smoothing); a run that fails
/// part-way, or whose smoothing fails, is an [`RunOutcome::error`] beside what it produced.
pub fn run_controller(
    problem: &RunProblem,
    kind: ControllerKind,
    options: RunOptions,
    observer: &mut dyn FnMut(Stage),
) -> Result<RunOutcome> {
    let (problem, selection) = if problem.start_rule.chosen_by_run() && kind != ControllerKind::Global {
        observer(Stage::ChoosingStart);
        let selection = select_start(problem, kind, options.candidates)?;
        (Cow::Owned(selection.fixed_problem(problem)), Some(selection))
    } else {
        (Cow::Borrowed(problem), None)
    };
    let in_run = problem.in_run(kind);
    let on_step = &mut |k| observer(Stage::Step(k));
    let (mut trajectory, failure) = if kind == ControllerKind::Global {
        // The global programme plans from the start rule itself (every branch at the tilt, or
        // any tilt).
        let (trajectory, failure, _) = crate::global::plan_global(&problem, on_step).map_err(problem.in_run(kind))?;
        (trajectory, failure)
    } else {
        let mut controller =
            build_controller(kind, &problem.robot, problem.seam.task(), &problem.controller).map_err(problem.in_run(kind))?;
        follow_seam(&problem.robot, &problem.seam, &problem.start, controller.as_mut(), on_step)
    };
    if let Some(downhand) = &problem.controller.downhand {
        trajectory.annotate_downhand(downhand, &problem.robot.chain);
    }
    if let Some(error) = failure {
        let (step, time) = trajectory.records.last().map_or((0, 0.0), |r| (r.step, r.time));
        let error = in_run(error);
        let failure = Some(RunFailure::of(&error, step, time));
        return Ok(RunOutcome { run: ControllerRun { trajectory, smoothed: None, failure }, selection, error: Some(error) });
    }
    let (smoothed, error) = if options.smooth {
        observer(Stage::Smoothing);
        match smooth_trajectory(&problem, &trajectory) {
            Ok(smoothed) => (Some(smoothed), None),
            Err(error @ Error::Run { .. }) => (None, Some(error)),
            Err(error) => return Err(error),
        }
    } else {
        (None, None)
    };
    Ok(RunOutcome { run: ControllerRun { trajectory, smoothed, failure: None }, selection, error })
}

/// The raw trajectory of controller `kind` on `problem` (which needs a `[seam]` and a
/// `[start]`): [`run_controller`] without smoothing, a run that fails part-way an error.
/// Errors name the file (and, past the start, the controller and the step).
pub fn plan(problem: &Problem, kind: ControllerKind) -> Result<Trajectory> {
    let outcome = run_controller(&problem.run_problem()?, kind, RunOptions::RAW, &mut |_| {})?;
    outcome.error.map_or(Ok(outcome.run.trajectory), Err)
}

/// Smooths a raw trajectory of `problem` and measures the cost against its seam. Errors name
/// the file, the controller and the sample, or `limits` for a joint without an acceleration
/// or jerk limit (inside [`Error::Run`]).
pub fn smooth_trajectory(problem: &RunProblem, trajectory: &Trajectory) -> Result<SmoothedRun> {
    let robot = &problem.robot;
    let in_run = problem.in_run(trajectory.controller);
    if let Some(reason) = robot.missing_limit(&["acceleration", "jerk"]) {
        return Err(in_run(Error::InvalidField { file: problem.file.clone(), field: "limits".into(), reason }));
    }
    let limits: Vec<JointLimits> = robot.joints.iter().map(|joint| joint.limits).collect();
    let smooth = || {
        let smoother = Smoother::new(&limits, problem.smoothing)?;
        let raw: Vec<JointVector> = trajectory.records.iter().map(|record| record.q).collect();
        let smoothed = smoother.smooth(&raw, problem.seam.dt())?;
        // Arcs as chords within 1e-9 of the robot's size of the circle: far below any deviation.
        let seam_path = problem.seam.path_polyline(1e-9 * robot.length_scale());
        let metrics = smoothing_metrics(&robot.chain, &limits, &raw, &smoothed, &seam_path)?;
        Ok(SmoothedRun { trajectory: smoothed, metrics })
    };
    smooth().map_err(in_run)
}
