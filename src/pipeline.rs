//! The whole data flow for one controller: problem → planner → raw trajectory → smoother →
//! smoothing metrics. `run` and `compare` both go through here, so that what they write is
//! computed the same way.

use crate::controller::ControllerKind;
use crate::error::{Error, Result};
use crate::kinematics::JointVector;
use crate::planner::{in_run, plan};
use crate::problem::Problem;
use crate::robot::JointLimits;
use crate::smoothing::{SmoothedTrajectory, Smoother, SmoothingMetrics, smoothing_metrics};
use crate::trajectory::Trajectory;

/// A smoothed trajectory and what smoothing cost.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedRun {
    /// The jerk-limited trajectory, from rest to rest.
    pub trajectory: SmoothedTrajectory,
    /// Its deviation from the seam and from the raw path, added duration and limit usage.
    pub metrics: SmoothingMetrics,
}

/// One controller's raw trajectory and, unless smoothing was skipped, its smoothed version.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerRun {
    /// The per-step raw trajectory.
    pub trajectory: Trajectory,
    /// The smoothed trajectory, when smoothing was asked for.
    pub smoothed: Option<SmoothedRun>,
}

/// What became of smoothing a raw trajectory.
#[derive(Debug)]
pub enum SmoothingOutcome {
    /// Smoothing was not asked for.
    Skipped,
    /// The smoothed trajectory and its metrics.
    Smoothed(SmoothedRun),
    /// Smoothing failed; the error names the file, the controller and the sample.
    Failed(Error),
}

/// One controller's raw trajectory and what became of smoothing it: a smoothing failure does
/// not discard the raw trajectory, which is valid on its own.
#[derive(Debug)]
pub struct PlannedRun {
    /// The per-step raw trajectory.
    pub trajectory: Trajectory,
    /// The smoothing outcome.
    pub smoothing: SmoothingOutcome,
}

/// Plans `problem` with controller `kind` and, when `smooth` is set, smooths the result with
/// the problem's `[smoothing]` settings; fails only when planning fails.
pub fn plan_and_smooth(problem: &Problem, kind: ControllerKind, smooth: bool) -> Result<PlannedRun> {
    let trajectory = plan(problem, kind)?;
    let smoothing = if smooth {
        match smooth_trajectory(problem, &trajectory) {
            Ok(smoothed) => SmoothingOutcome::Smoothed(smoothed),
            Err(error) => SmoothingOutcome::Failed(error),
        }
    } else {
        SmoothingOutcome::Skipped
    };
    Ok(PlannedRun { trajectory, smoothing })
}

/// Plans `problem` with controller `kind` and, when `smooth` is set, smooths the result with
/// the problem's `[smoothing]` settings; a smoothing failure is an error here (see
/// [`plan_and_smooth`] to keep the raw trajectory).
pub fn run_controller(problem: &Problem, kind: ControllerKind, smooth: bool) -> Result<ControllerRun> {
    let planned = plan_and_smooth(problem, kind, smooth)?;
    let smoothed = match planned.smoothing {
        SmoothingOutcome::Skipped => None,
        SmoothingOutcome::Smoothed(smoothed) => Some(smoothed),
        SmoothingOutcome::Failed(error) => return Err(error),
    };
    Ok(ControllerRun { trajectory: planned.trajectory, smoothed })
}

/// Smooths a raw trajectory of `problem` and measures the cost against its seam. Errors name
/// the file, the controller and the sample.
pub fn smooth_trajectory(problem: &Problem, trajectory: &Trajectory) -> Result<SmoothedRun> {
    let seam = problem.seam.as_ref().ok_or_else(|| Error::InvalidField {
        file: problem.origin.display_name(),
        field: "seam".into(),
        reason: "missing: smoothing measures the deviation from a [seam]".into(),
    })?;
    let robot = &problem.robot;
    let limits: Vec<JointLimits> = robot.joints.iter().map(|joint| joint.limits).collect();
    let smooth = || {
        let smoother = Smoother::new(&limits, problem.smoothing)?;
        let raw: Vec<JointVector> = trajectory.records.iter().map(|record| record.q).collect();
        let smoothed = smoother.smooth(&raw, seam.dt())?;
        let metrics = smoothing_metrics(&robot.chain, &limits, &raw, &smoothed, &seam.waypoint_positions())?;
        Ok(SmoothedRun { trajectory: smoothed, metrics })
    };
    smooth().map_err(in_run(problem, trajectory.controller))
}
