//! The raw trajectory a controller produced: one record per step, its summary, its CSV.

use std::io::Write;

use crate::controller::{ControllerKind, QpFailure, StepOutcome, StepStatus};
use crate::error::{Error, Result};
use crate::kinematics::{JointKind, JointVector};
use crate::robot::Robot;

/// A limit counts as exceeded when passed by more than this fraction of its size (at least
/// of 1): the projection scheme's gain puts a joint exactly on its rate limit, up to round-off.
pub const LIMIT_TOLERANCE: f64 = 1e-9;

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
    /// `‖v − J_task qd‖`: the task velocity not achieved (the QP's slack norm).
    pub task_residual: f64,
    /// How the command was obtained; `None` for the final record.
    pub status: Option<StepStatus>,
    /// Solver iterations.
    pub iterations: u32,
    /// Wall time of the controller's whole step: kinematics, gradient and solve (µs).
    pub solve_us: f64,
}

/// The trajectory of one controller on one problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Which controller produced it.
    pub controller: ControllerKind,
    /// The records, step 0 to the final state.
    pub records: Vec<StepRecord>,
}

/// How often and how badly a limit was exceeded.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Violations {
    /// Number of (record, joint) pairs beyond the limit.
    pub count: usize,
    /// The largest excess (rad / length unit, or per s for rates); 0 when none.
    pub worst: f64,
    /// The joint (0-based) and step of the largest excess.
    pub worst_at: Option<(usize, usize)>,
}

impl Violations {
    fn add(&mut self, excess: f64, allowance: f64, joint: usize, step: usize) {
        if excess > allowance {
            self.count += 1;
            if excess > self.worst {
                self.worst = excess;
                self.worst_at = Some((joint, step));
            }
        }
    }
}

/// How many steps had each [`StepOutcome`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OutcomeCounts {
    /// Closed-form steps (pinv, projection).
    pub exact: usize,
    /// QP solved to full accuracy.
    pub solved: usize,
    /// QP solved to reduced accuracy.
    pub almost_solved: usize,
    /// QP failed; the fallback step was used.
    pub fallback: usize,
}

/// The figures that decide between controllers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Smallest manipulability along the trajectory (length³) and the step where it occurs.
    pub min_manipulability: (f64, usize),
    /// Mean manipulability over all records (length³).
    pub mean_manipulability: f64,
    /// Manipulability at the start and at the end (length³).
    pub first_and_last_manipulability: (f64, f64),
    /// Largest position error (length unit).
    pub max_position_error: f64,
    /// Largest orientation error (rad).
    pub max_orientation_error: f64,
    /// Largest task residual (slack norm).
    pub max_task_residual: f64,
    /// Joint position limit violations (rad / length unit).
    pub position_violations: Violations,
    /// Joint rate limit violations (rad/s / length unit/s).
    pub rate_violations: Violations,
    /// Steps whose QP failed and used the fallback.
    pub fallback_steps: usize,
    /// Steps that dropped an acceleration bound.
    pub acceleration_relaxed_steps: usize,
    /// How many steps had each outcome.
    pub outcomes: OutcomeCounts,
    /// The first QP fallback step and why its QP failed.
    pub first_fallback: Option<(usize, QpFailure)>,
    /// Steps whose Jacobian was singular (see [`StepStatus::singular`]).
    pub singular_steps: usize,
    /// The first of them and its σ_min.
    pub first_singular: Option<(usize, f64)>,
    /// Median, 99th percentile and largest per-step solve time (µs).
    pub solve_us: (f64, f64, f64),
}

impl Trajectory {
    /// The summary figures, limits taken from `robot`.
    pub fn summary(&self, robot: &Robot) -> Summary {
        let records = &self.records;
        let mut min = (f64::INFINITY, 0);
        let mut summary = Summary {
            min_manipulability: min,
            mean_manipulability: 0.0,
            first_and_last_manipulability: (
                records.first().map_or(0.0, |r| r.manipulability),
                records.last().map_or(0.0, |r| r.manipulability),
            ),
            max_position_error: 0.0,
            max_orientation_error: 0.0,
            max_task_residual: 0.0,
            position_violations: Violations::default(),
            rate_violations: Violations::default(),
            fallback_steps: 0,
            acceleration_relaxed_steps: 0,
            outcomes: OutcomeCounts::default(),
            first_fallback: None,
            singular_steps: 0,
            first_singular: None,
            solve_us: (0.0, 0.0, 0.0),
        };
        let mut sum = 0.0;
        for record in records {
            if record.manipulability < min.0 {
                min = (record.manipulability, record.step);
            }
            sum += record.manipulability;
            summary.max_position_error = summary.max_position_error.max(record.position_error);
            summary.max_orientation_error =
                summary.max_orientation_error.max(record.orientation_error);
            summary.max_task_residual = summary.max_task_residual.max(record.task_residual);
            for (j, joint) in robot.joints.iter().enumerate() {
                let limits = &joint.limits;
                let q = record.q[j];
                let allowance = |limit: f64| LIMIT_TOLERANCE * limit.abs().max(1.0);
                summary.position_violations.add(
                    limits.min - q,
                    allowance(limits.min),
                    j,
                    record.step,
                );
                summary.position_violations.add(
                    q - limits.max,
                    allowance(limits.max),
                    j,
                    record.step,
                );
                let excess = record.rate[j].abs() - limits.velocity;
                summary
                    .rate_violations
                    .add(excess, allowance(limits.velocity), j, record.step);
            }
            if let Some(status) = record.status {
                summary.count(record, status);
            }
        }
        summary.min_manipulability = min;
        summary.mean_manipulability = sum / records.len().max(1) as f64;
        let mut times: Vec<f64> = records
            .iter()
            .filter(|r| r.status.is_some())
            .map(|r| r.solve_us)
            .collect();
        times.sort_by(f64::total_cmp);
        summary.solve_us = (
            percentile(&times, 0.5),
            percentile(&times, 0.99),
            times.last().copied().unwrap_or(0.0),
        );
        summary
    }

    /// The CSV header for `robot`: joint columns in the robot's joint order, units in the names.
    pub fn csv_header(robot: &Robot) -> Vec<String> {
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
            format!("pos_err_{unit}"),
            "ori_err_rad".to_string(),
            "slack_norm".to_string(),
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
        let header = Self::csv_header(robot);
        let csv_error = |e: csv::Error| {
            let source = match e.into_kind() {
                csv::ErrorKind::Io(source) => source,
                other => std::io::Error::other(format!("{other:?}")),
            };
            Error::Write { what: "trajectory CSV", source }
        };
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
                ]);
            for (column, value) in numbers.enumerate() {
                if !value.is_finite() {
                    return Err(Error::NonFinite {
                        step: record.step,
                        what: header[column + 1].clone(),
                    });
                }
                row.push(value.to_string());
            }
            row.push(
                record
                    .status
                    .map_or_else(|| "end".to_string(), |s| s.to_string()),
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

impl Summary {
    fn count(&mut self, record: &StepRecord, status: StepStatus) {
        let outcomes = &mut self.outcomes;
        match status.outcome {
            StepOutcome::Exact => outcomes.exact += 1,
            StepOutcome::Solved => outcomes.solved += 1,
            StepOutcome::AlmostSolved => outcomes.almost_solved += 1,
            StepOutcome::Fallback(failure) => {
                outcomes.fallback += 1;
                self.fallback_steps += 1;
                self.first_fallback.get_or_insert((record.step, failure));
            }
        }
        self.acceleration_relaxed_steps += usize::from(status.acceleration_relaxed);
        if status.singular {
            self.singular_steps += 1;
            self.first_singular.get_or_insert((record.step, record.sigma_min));
        }
    }
}

/// The `p`-quantile (nearest rank) of sorted `values`; 0 when empty.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (p * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}
