//! The comparison report: one self-contained HTML page with charts and a 3-D view of the cell,
//! and the same figures and findings as a Markdown file.
//!
//! The input is plain data ([`ReportInput`]: the robot, the seam, one [`RunSeries`] per
//! controller and, when there are any, the sections a command adds: how a `best_run` start
//! rule chose each start ([`StartChoice`]) and the best possible min w ([`BoundFigures`])),
//! independent of how the controllers work, so that anything that produced a trajectory can
//! be reported; [`RunSeries::from_trajectory`] and [`ReportInput::for_seam`]
//! make it from the planner's output. [`RunSummary`] computes every figure of one run — the one
//! place they are computed: the console summary of `run` and `compare`, the table of
//! `report.md` and the table of `report.html` all show its fields. [`render_markdown`] and
//! [`render_html`] turn the input into the two documents (the table and the paragraphs on what
//! happened are built once, in `table` and `narrative`, and only laid out twice), and
//! [`write_markdown`], [`write_html`] write them atomically.
//!
//! The page needs nothing at view time: the charts are inline SVG drawn with the crate's SVG primitives (`crate::svg`), the
//! 3-D view is a hand-written canvas script (`viewer.js`) fed with frame poses computed here by
//! [`crate::kinematics::forward_kinematics`], and all data is embedded as JSON.
//!
//! ## Time axes
//! Every line chart is drawn against the raw trajectory's time, so that one time cursor fits
//! them all. A smoothed trajectory runs on its own, longer clock; its samples are drawn at the
//! raw time of the point of the path they are on ([`JointTrajectory::path_t_s`]), and a chart
//! of its own clock against that raw time shows where smoothing slows down.
//!
//! ## The 3-D view's world frame
//! The chain's reference frame is on the positioner table, which moves. The view instead keeps
//! the ground still: its world frame is the frame attached to the link after the last leading
//! positioner joint (frame 2 for the paper's table → rotary → tilt → robot chain, see
//! [`world_frame_index`]). In the chain, the positioner's joints come first, so the link after
//! them is the positioner base, which is also the ground the robot stands on. In that frame the
//! robot's base stays put, and the table, the seam drawn on it and the torch's trace on the
//! workpiece tilt and turn with `q1, q2`. With no positioner joint the world frame is the table
//! frame.

mod bound;
mod cells;
mod charts;
mod downhand;
mod format;
mod html;
mod markdown;
mod narrative;
mod scene;
mod series;
mod starts;
mod summary;
mod table;

use std::path::Path;

use crate::error::{Error, Result, RunFailure};
use crate::output::write_atomically;
use crate::robot::Robot;
use crate::smoothing::{SmoothingMethod, SmoothingMetrics};

pub use bound::{BoundFigures, FreeStartBound, lines as bound_lines};
pub use downhand::{DownhandSeries, DownhandSummary};
pub use markdown::{render_markdown, write_markdown};
pub use starts::{StartChoice, StartOption, StartRunFigures, starts_text};
pub use scene::{FRAME_ROTATION_QUANTUM, frame_length_quantum, world_frame_index, world_frames};
pub use summary::{
    Bound, JointPeak, JointViolation, LIMIT_TOLERANCE, RunSummary, SmoothingSummary,
    Violations, nearest_rank_percentile,
};

/// Everything the report shows.
#[derive(Debug, Clone)]
pub struct ReportInput<'a> {
    /// Page title (plain text; escaped when written).
    pub title: String,
    /// The robot–positioner system: DH chain, joint names, limits, which joints are
    /// positioner joints; its `length_unit` is the unit of every length below.
    pub robot: &'a Robot,
    /// The seam as a polyline of positions in the table (base) frame (length unit); may be
    /// empty.
    pub seam: Vec<[f64; 3]>,
    /// One run per controller, drawn in this order and colour.
    pub runs: Vec<RunSeries>,
    /// How a `best_run` start rule chose each controller's start, one per controller that had
    /// the choice: the "Starts" section, shown when not empty.
    pub starts: Vec<StartChoice>,
    /// The best possible min w (the global programme's bracket): the "Best possible min w"
    /// section, shown when given.
    pub bound: Option<BoundFigures>,
}

/// One controller's trajectory, one entry per record: the state at the start of each control
/// step, and the final state.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSeries {
    /// Controller name (`pinv`, `projection`, `qp`, ...), shown in legends and the selector.
    pub controller: String,
    /// Time of each step (s), increasing.
    pub t_s: Vec<f64>,
    /// Joint values at each step (rad / length unit), `robot.dof()` per step.
    pub q: Vec<Vec<f64>>,
    /// Joint rates commanded at each step (rad/s / length unit per s), `robot.dof()` per step.
    pub qd: Vec<Vec<f64>>,
    /// Manipulability `w = sqrt(det(J Jᵀ))` at each step (length³).
    pub manipulability: Vec<f64>,
    /// Smallest singular value of the 6×n Jacobian at each step (≥ 0; its columns mix
    /// length units per rad and plain numbers, as the Jacobian's rows do).
    pub sigma_min: Vec<f64>,
    /// Tool-point position error at each step (length unit, ≥ 0).
    pub position_error: Vec<f64>,
    /// Tool orientation error at each step (rad, ≥ 0).
    pub orientation_error: Vec<f64>,
    /// Task velocity not achieved at each step, `‖v − J qd‖` (the task residual; length
    /// unit/s and rad/s mixed, as the task rows are; ≥ 0).
    pub task_residual: Vec<f64>,
    /// Wall time of each step's controller work (µs, ≥ 0).
    pub solve_us: Vec<f64>,
    /// What each step had to give up; `None` for a record without a command of its own (the
    /// final state, at rest), which also has no solve time that counts.
    pub flags: Vec<Option<StepFlags>>,
    /// The jerk-limited version of the trajectory and what it cost, when one was made.
    pub smoothed: Option<SmoothedSeries>,
    /// How the run failed part-way, when it did: the series then ends at the failing step,
    /// and the report marks the run failed.
    pub failure: Option<RunFailure>,
    /// The torch's angle to gravity at each step and its bound, when the problem has
    /// `[downhand]`.
    pub downhand: Option<DownhandSeries>,
}

/// What a control step had to give up to produce its command.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepFlags {
    /// The solver failed and a fallback step was used; the failure's name (as in the CSV's
    /// `fallback_<name>` status).
    pub fallback: Option<&'static str>,
    /// An acceleration bound was dropped for at least one joint.
    pub acceleration_relaxed: bool,
    /// The task velocity alone needed more than a joint's rate limit.
    pub task_exceeds_rate_limit: bool,
    /// The Jacobian was singular (`σ_min ≤` [`crate::controller::SINGULAR_TOLERANCE`] `· σ_max`):
    /// the lost direction was dropped (pinv, projection) or damped (qp).
    pub singular: bool,
}

/// A smoothed trajectory: its samples and what smoothing cost.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedSeries {
    /// How it was smoothed.
    pub method: SmoothingMethod,
    /// Its samples, on its own time grid.
    pub joints: JointTrajectory,
    /// Deviation from the seam (one per sample) and from the raw path, added duration, limit
    /// usage, as [`crate::smoothing::smoothing_metrics`] measured them.
    pub metrics: SmoothingMetrics,
}

/// Joint values and rates on a time grid of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    /// Time of each sample (s), increasing.
    pub t_s: Vec<f64>,
    /// The raw time of the point of the path each sample is on (s), non-decreasing.
    pub path_t_s: Vec<f64>,
    /// Joint values (rad / length unit), `robot.dof()` per sample.
    pub q: Vec<Vec<f64>>,
    /// Joint rates (rad/s / length unit per s), `robot.dof()` per sample.
    pub qd: Vec<Vec<f64>>,
}

/// The report page for `input`: one HTML document with every style, script, chart and datum
/// inline. Fails, naming the run, field and step, when the input is inconsistent (lengths
/// that disagree, a non-finite value, time not increasing, no runs).
pub fn render_html(input: &ReportInput<'_>) -> Result<String> {
    input.validate()?;
    html::page(input)
}

/// Writes [`render_html`]'s page to `path` atomically: on failure `path` is left as it was.
pub fn write_html(path: &Path, input: &ReportInput<'_>) -> Result<()> {
    write_document(path, &render_html(input)?)
}

/// Writes `text` to `path` atomically.
fn write_document(path: &Path, text: &str) -> Result<()> {
    write_atomically(path, |out| {
        out.write_all(text.as_bytes())
            .map_err(|source| Error::Io { path: path.to_path_buf(), action: "cannot write", source })
    })
}

/// One line on the robot and the runs, under the title of both documents.
fn subtitle(input: &ReportInput<'_>) -> String {
    let robot = input.robot;
    let positioner = robot.joints.iter().filter(|j| j.positioner).count();
    let steps = input.runs.iter().map(|r| r.flags.iter().filter(|f| f.is_some()).count()).max().unwrap_or(0);
    format!(
        "{} · {} joints ({} positioner, {} arm) · lengths in {} · {} controllers, up to {} control steps",
        robot.name,
        robot.dof(),
        positioner,
        robot.dof() - positioner,
        robot.length_unit.symbol(),
        input.runs.len(),
        steps
    )
}

impl ReportInput<'_> {
    /// Checks that every series is complete and finite; see [`render_html`].
    pub fn validate(&self) -> Result<()> {
        if self.runs.is_empty() {
            return Err(invalid("report", "has no runs"));
        }
        for (i, point) in self.seam.iter().enumerate() {
            if point.iter().any(|v| !v.is_finite()) {
                return Err(invalid(&format!("report seam point {i}"), "is not finite"));
            }
        }
        for (i, run) in self.runs.iter().enumerate() {
            if self.runs[..i].iter().any(|other| other.controller == run.controller) {
                return Err(invalid(&format!("report run `{}`", run.controller), "appears twice"));
            }
            run.validate(self.robot)?;
        }
        for choice in &self.starts {
            choice.validate()?;
        }
        if let Some(bound) = &self.bound {
            bound.validate()?;
        }
        Ok(())
    }
}

impl RunSeries {
    /// Number of records.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the run has no record.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The solve times of the records that carry a command of their own (µs).
    pub fn commanded_solve_us(&self) -> Vec<f64> {
        self.solve_us.iter().zip(&self.flags).filter(|(_, flags)| flags.is_some()).map(|(&us, _)| us).collect()
    }

    fn validate(&self, robot: &Robot) -> Result<()> {
        let what = format!("report run `{}`", self.controller);
        if self.is_empty() {
            return Err(invalid(&what, "has no steps"));
        }
        check_time(&what, "t_s", &self.t_s)?;
        check_joint_rows(&what, "q", &self.q, self.len(), robot.dof())?;
        check_joint_rows(&what, "qd", &self.qd, self.len(), robot.dof())?;
        for (field, values) in [
            ("manipulability", &self.manipulability),
            ("sigma_min", &self.sigma_min),
            ("position_error", &self.position_error),
            ("orientation_error", &self.orientation_error),
            ("task_residual", &self.task_residual),
            ("solve_us", &self.solve_us),
        ] {
            check_nonnegative(&what, field, values, self.len())?;
        }
        if self.flags.len() != self.len() {
            let reason = format!("has {} values for {} steps", self.flags.len(), self.len());
            return Err(invalid(&format!("{what} flags"), &reason));
        }
        if let Some(smoothed) = &self.smoothed {
            smoothed.validate(&format!("{what} smoothed"), robot)?;
        }
        if let Some(failure) = &self.failure
            && !failure.time.is_finite()
        {
            return Err(invalid(&format!("{what} failure time"), "is not finite"));
        }
        if let Some(downhand) = &self.downhand {
            downhand.validate(&what, self.len())?;
        }
        Ok(())
    }
}

impl SmoothedSeries {
    fn validate(&self, what: &str, robot: &Robot) -> Result<()> {
        let joints = &self.joints;
        let samples = joints.t_s.len();
        if samples == 0 {
            return Err(invalid(what, "has no samples"));
        }
        check_time(what, "t_s", &joints.t_s)?;
        check_column(what, "path_t_s", &joints.path_t_s, samples)?;
        if let Some(i) = joints.path_t_s.windows(2).position(|pair| pair[1] < pair[0]) {
            return Err(invalid(&format!("{what} path_t_s[{}]", i + 1), "decreases"));
        }
        check_joint_rows(what, "q", &joints.q, samples, robot.dof())?;
        check_joint_rows(what, "qd", &joints.qd, samples, robot.dof())?;
        let metrics = &self.metrics;
        check_nonnegative(what, "seam_deviation", &metrics.seam_deviation, samples)?;
        let usage = &metrics.limit_usage;
        for (field, values) in
            [("velocity usage", &usage.velocity), ("acceleration usage", &usage.acceleration), ("jerk usage", &usage.jerk)]
        {
            check_nonnegative(what, field, values, robot.dof())?;
        }
        for (field, value) in [
            ("max_seam_deviation", metrics.max_seam_deviation),
            ("max_raw_path_deviation", metrics.max_raw_path_deviation),
            ("max_orientation_deviation", metrics.max_orientation_deviation),
            ("raw_duration", metrics.raw_duration),
            ("smoothed_duration", metrics.smoothed_duration),
            ("added_duration", metrics.added_duration),
        ] {
            if !value.is_finite() {
                return Err(invalid(&format!("{what} {field}"), "is not finite"));
            }
        }
        Ok(())
    }
}

fn invalid(what: &str, reason: &str) -> Error {
    Error::InvalidInput { what: what.to_string(), reason: reason.to_string() }
}

fn check_column(what: &str, field: &str, values: &[f64], steps: usize) -> Result<()> {
    if values.len() != steps {
        let reason = format!("has {} values for {steps} steps", values.len());
        return Err(invalid(&format!("{what} {field}"), &reason));
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(step) => Err(invalid(&format!("{what} {field}[{step}]"), "is not finite")),
        None => Ok(()),
    }
}

fn check_nonnegative(what: &str, field: &str, values: &[f64], count: usize) -> Result<()> {
    check_column(what, field, values, count)?;
    match values.iter().position(|&v| v < 0.0) {
        Some(i) => Err(invalid(&format!("{what} {field}[{i}]"), "is negative")),
        None => Ok(()),
    }
}

fn check_time(what: &str, field: &str, t_s: &[f64]) -> Result<()> {
    check_column(what, field, t_s, t_s.len())?;
    match t_s.windows(2).position(|pair| pair[1] <= pair[0]) {
        Some(step) => Err(invalid(&format!("{what} {field}[{}]", step + 1), "does not increase")),
        None => Ok(()),
    }
}

fn check_joint_rows(what: &str, field: &str, rows: &[Vec<f64>], steps: usize, dof: usize) -> Result<()> {
    if rows.len() != steps {
        let reason = format!("has {} rows for {steps} steps", rows.len());
        return Err(invalid(&format!("{what} {field}"), &reason));
    }
    for (step, row) in rows.iter().enumerate() {
        if row.len() != dof {
            let reason = format!("has {} values, but the robot has {dof} joints", row.len());
            return Err(invalid(&format!("{what} {field}[{step}]"), &reason));
        }
        if row.iter().any(|v| !v.is_finite()) {
            return Err(invalid(&format!("{what} {field}[{step}]"), "is not finite"));
        }
    }
    Ok(())
}
