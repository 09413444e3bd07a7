//! Report input from the planner's output: a [`Trajectory`] and its smoothed run become a
//! [`RunSeries`], a seam and its controller runs a [`ReportInput`].

use super::{DownhandSeries, JointTrajectory, ReportInput, RunSeries, SmoothedSeries, StepFlags};
use crate::controller::{StepOutcome, StepStatus};
use crate::trajectory::{ControllerRun, SmoothedRun, Trajectory};
use crate::robot::Robot;
use crate::seam::Seam;

impl StepFlags {
    /// The flags of a controller's step status.
    pub fn of(status: &StepStatus) -> Self {
        Self {
            fallback: match status.outcome {
                StepOutcome::Fallback(failure) => Some(failure.name()),
                StepOutcome::Exact | StepOutcome::Solved | StepOutcome::AlmostSolved => None,
            },
            acceleration_relaxed: status.acceleration_relaxed,
            task_exceeds_rate_limit: status.task_exceeds_rate_limit,
            singular: status.singular,
        }
    }
}

impl RunSeries {
    /// The series of `trajectory` of `robot`, with its smoothed version when given.
    pub fn from_trajectory(trajectory: &Trajectory, smoothed: Option<&SmoothedRun>, robot: &Robot) -> Self {
        let dof = robot.dof();
        let records = &trajectory.records;
        let column = |value: fn(&crate::trajectory::StepRecord) -> f64| records.iter().map(value).collect();
        Self {
            controller: trajectory.label.to_string(),
            t_s: column(|r| r.time),
            q: records.iter().map(|r| r.q.as_slice()[..dof].to_vec()).collect(),
            qd: records.iter().map(|r| r.rate.as_slice()[..dof].to_vec()).collect(),
            manipulability: column(|r| r.manipulability),
            sigma_min: column(|r| r.sigma_min),
            position_error: column(|r| r.position_error),
            orientation_error: column(|r| r.orientation_error),
            task_residual: column(|r| r.task_residual),
            solve_us: column(|r| r.solve_us),
            flags: records.iter().map(|r| r.status.as_ref().map(StepFlags::of)).collect(),
            smoothed: smoothed.map(|run| SmoothedSeries::from_run(run, dof)),
            failure: None,
            downhand: trajectory.downhand.map(|downhand| DownhandSeries {
                max_angle: downhand.max_angle,
                gravity: downhand.gravity.into(),
                angle: records.iter().map(|r| r.gravity_angle.unwrap_or(f64::NAN)).collect(),
            }),
        }
    }

    /// The series of one controller run of `robot`.
    pub fn from_run(run: &ControllerRun, robot: &Robot) -> Self {
        Self { failure: run.failure.clone(), ..Self::from_trajectory(&run.trajectory, run.smoothed.as_ref(), robot) }
    }
}

impl SmoothedSeries {
    /// The series of a smoothed run of a `dof`-joint robot.
    pub fn from_run(run: &SmoothedRun, dof: usize) -> Self {
        let samples = &run.trajectory.samples;
        Self {
            method: run.trajectory.method,
            joints: JointTrajectory {
                t_s: samples.iter().map(|s| s.t).collect(),
                path_t_s: samples.iter().map(|s| s.path_time).collect(),
                q: samples.iter().map(|s| s.q.as_slice()[..dof].to_vec()).collect(),
                qd: samples.iter().map(|s| s.qd.as_slice()[..dof].to_vec()).collect(),
            },
            metrics: run.metrics.clone(),
        }
    }
}

impl<'a> ReportInput<'a> {
    /// The report of `runs` of `robot` along `seam`, titled `title` (plain text), with the
    /// seam's path (arcs as fine chords) as the drawn seam and no "Starts" or bound section.
    pub fn for_seam(title: String, robot: &'a Robot, seam: &Seam, runs: &[ControllerRun]) -> Self {
        Self {
            title,
            robot,
            // Arcs drawn as chords within 1e-4 of the robot's size of the circle.
            seam: seam.path_polyline(1e-4 * robot.length_scale()).iter().map(|p| [p.x, p.y, p.z]).collect(),
            runs: runs.iter().map(|run| RunSeries::from_run(run, robot)).collect(),
            starts: Vec::new(),
            bound: None,
        }
    }
}
