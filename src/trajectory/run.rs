//! What one controller's run made of its raw trajectory: the trajectory, its smoothed version
//! and how it failed, and their CSVs. Plain data, read by the reports and the exports.

use super::Trajectory;
use crate::error::{Result, RunFailure};
use crate::output::OutputFile;
use crate::robot::Robot;
use crate::smoothing::{SmoothedTrajectory, SmoothingMetrics, write_smoothed_csv};

/// A smoothed trajectory and what smoothing cost.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedRun {
    /// The jerk-limited trajectory, from rest to rest.
    pub trajectory: SmoothedTrajectory,
    /// Its deviation from the seam and from the raw path, added duration and limit usage.
    pub metrics: SmoothingMetrics,
}

/// One controller's raw trajectory and, unless smoothing was skipped or failed, its smoothed
/// version; a run that failed part-way is kept up to the failing step, unsmoothed.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerRun {
    /// The per-step raw trajectory (up to the failing step when the run failed).
    pub trajectory: Trajectory,
    /// The smoothed trajectory, when smoothing was asked for and succeeded.
    pub smoothed: Option<SmoothedRun>,
    /// How the run failed part-way, if it did.
    pub failure: Option<RunFailure>,
}

impl ControllerRun {
    /// The run's CSVs, rendered for `robot`: `<controller>.csv` (one row per step, see
    /// [`Trajectory::write_csv`]) and, when smoothed, `<controller>_smoothed.csv` (see
    /// [`write_smoothed_csv`]). Fails, writing nothing, on a non-finite value.
    pub fn csv_files(&self, robot: &Robot) -> Result<Vec<OutputFile>> {
        let controller = self.trajectory.controller;
        let mut raw = Vec::new();
        self.trajectory.write_csv(robot, &mut raw)?;
        let mut files = vec![OutputFile { name: format!("{controller}.csv"), contents: raw }];
        if let Some(smoothed) = &self.smoothed {
            let mut contents = Vec::new();
            write_smoothed_csv(&mut contents, &smoothed.trajectory, &smoothed.metrics.seam_deviation, robot.length_unit)?;
            files.push(OutputFile { name: format!("{controller}_smoothed.csv"), contents });
        }
        Ok(files)
    }
}
