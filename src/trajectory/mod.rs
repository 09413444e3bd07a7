//! The raw trajectory a controller produced: one record per step, and its CSV; and, in [`run`],
//! what a run made of it ([`ControllerRun`]: the raw trajectory, its smoothed version, how it
//! failed), the plain data the reports read. Its figures are computed by
//! [`crate::report::RunSummary`], from [`crate::report::RunSeries::from_trajectory`].

pub mod run;

pub use run::{ControllerRun, SmoothedRun};

use std::io::Write;

use crate::controller::{ControllerKind, StepStatus};
use crate::downhand::{Downhand, DownhandStep};
use crate::error::{Error, Result};
use crate::output::csv_write_error;
use crate::kinematics::{Chain, JointKind, JointVector};
use crate::robot::Robot;

/// One row: the state at the start of step `k` and the command computed from it. The last
/// record (`status = None`) is the final state, at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Step index `k`.
    pub step: usize,
    /// Time `k · dt` (s).
    pub time: f64,
    /// Joint vector `q_k` (rad / length unit, padded).
    pub q: JointVector,
    /// Commanded rate `qd_k` (rad/s / length unit/s, padded); zero in the final record.
    pub rate: JointVector,
    /// Manipulability `w(q_k)` (length³).
    pub manipulability: f64,
    /// Smallest singular value of the 6×n Jacobian at `q_k`.
    pub sigma_min: f64,
    /// Distance of the tool point from the seam pose of step `k` (length unit).
    pub position_error: f64,
    /// Orientation error against the seam pose of step `k` (rad; approach-axis angle for the
    /// `torch_axis` task).
    pub orientation_error: f64,
    /// The task residual `‖v − J_task qd‖`: the task velocity not achieved.
    pub task_residual: f64,
    /// How the command was obtained; `None` for the final record.
    pub status: Option<StepStatus>,
    /// Solver iterations.
    pub iterations: u32,
    /// Wall time of the controller's whole step: kinematics, gradient and solve (µs).
    pub solve_us: f64,
    /// With `[downhand]`: the angle between the torch axis and gravity at `q_k` (rad).
    pub gravity_angle: Option<f64>,
    /// With `[downhand]`: what the step did to that angle; `None` for the final record.
    pub downhand: Option<DownhandStep>,
}

/// The trajectory of one controller on one problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Which controller produced it.
    pub controller: ControllerKind,
    /// The name reports list it under ([`crate::controller::Controller::label`]).
    pub label: &'static str,
    /// The records, step 0 to the final state.
    pub records: Vec<StepRecord>,
    /// The `[downhand]` bound its records were measured against, when the problem has one
    /// (see [`Trajectory::annotate_downhand`]).
    pub downhand: Option<Downhand>,
}

impl Trajectory {
    /// The CSV header for `robot`: joint columns in the robot's joint order, units in the
    /// names; `gravity_angle_deg` before `status` when `downhand` is set.
    pub fn csv_header(robot: &Robot, downhand: bool) -> Vec<String> {
        let unit = robot.length_unit.symbol();
        let mut header = vec!["step".to_string(), "t_s".to_string()];
        let joint_unit = |kind| match kind {
            JointKind::Revolute => "rad".to_string(),
            JointKind::Prismatic => unit.to_string(),
        };
        header.extend(
            robot
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| format!("q{}_{}", i + 1, joint_unit(j.kind))),
        );
        header.extend(
            robot
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| format!("qd{}_{}_s", i + 1, joint_unit(j.kind))),
        );
        header.extend([
            "manipulability".to_string(),
            "sigma_min".to_string(),
            format!("position_error_{unit}"),
            "orientation_error_rad".to_string(),
            "task_residual".to_string(),
        ]);
        if downhand {
            header.push("gravity_angle_deg".to_string());
        }
        header.extend([
            "status".to_string(),
            "iterations".to_string(),
            "solve_us".to_string(),
        ]);
        header
    }

    /// Writes the CSV (header, then one row per record). A non-finite number is an
    /// [`Error::NonFinite`] naming the step and the column; nothing after it is written, and
    /// [`crate::output::write_atomically`] then leaves no file.
    pub fn write_csv(&self, robot: &Robot, out: &mut dyn Write) -> Result<()> {
        let header = Self::csv_header(robot, self.downhand.is_some());
        let csv_error = csv_write_error("trajectory CSV");
        let mut writer = csv::Writer::from_writer(out);
        writer.write_record(&header).map_err(csv_error)?;
        let n = robot.dof();
        let mut row: Vec<String> = Vec::with_capacity(header.len());
        for record in &self.records {
            row.clear();
            row.push(record.step.to_string());
            let numbers = [record.time]
                .into_iter()
                .chain(record.q.iter().take(n).copied())
                .chain(record.rate.iter().take(n).copied())
                .chain([
                    record.manipulability,
                    record.sigma_min,
                    record.position_error,
                    record.orientation_error,
                    record.task_residual,
                ])
                .chain(record.gravity_angle.map(f64::to_degrees));
            for (column, value) in numbers.enumerate() {
                if !value.is_finite() {
                    return Err(Error::NonFinite {
                        step: record.step,
                        what: header[column + 1].clone(),
                    });
                }
                row.push(value.to_string());
            }
            let downhand = record.downhand.map_or("", DownhandStep::status_suffix);
            row.push(
                record
                    .status
                    .map_or_else(|| "end".to_string(), |s| format!("{s}{downhand}")),
            );
            row.push(record.iterations.to_string());
            if !record.solve_us.is_finite() {
                return Err(Error::NonFinite {
                    step: record.step,
                    what: "solve_us".into(),
                });
            }
            row.push(record.solve_us.to_string());
            writer.write_record(&row).map_err(csv_error)?;
        }
        writer.flush().map_err(|source| csv_error(source.into()))?;
        Ok(())
    }
}

impl Trajectory {
    /// Sets every record's `gravity_angle` (at its `q_k`) and every step's `downhand`
    /// classification against `downhand`, and the trajectory's `downhand`, for a trajectory
    /// of `chain`.
    pub fn annotate_downhand(&mut self, downhand: &Downhand, chain: &Chain) {
        let angles: Vec<f64> = self.records.iter().map(|r| downhand.angle_at(chain, &r.q)).collect();
        let steps = angles.len();
        for (k, record) in self.records.iter_mut().enumerate() {
            record.gravity_angle = Some(angles[k]);
            record.downhand = (k + 1 < steps).then(|| DownhandStep::of(angles[k], angles[k + 1], downhand.max_angle));
        }
        self.downhand = Some(*downhand);
    }
}
