//! The comparison report: one self-contained HTML page with charts and a 3-D view of the cell.
//!
//! The input is plain data ([`ReportInput`]: the robot, the seam and one [`RunSeries`] per
//! controller), independent of how the controllers work, so that anything that produced a
//! trajectory can be reported. [`render_html`] turns it into the page, [`write_html`] writes it
//! atomically, and [`RunSummary`] computes the figures the page's table shows (also usable for
//! a text report).
//!
//! The page needs nothing at view time: the charts are inline SVG generated here ([`svg`]), the
//! 3-D view is a hand-written canvas script (`viewer.js`) fed with frame poses computed here by
//! [`crate::kinematics::forward_kinematics`], and all data is embedded as JSON.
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

mod charts;
mod html;
mod scene;
mod summary;
pub mod svg;

use std::path::Path;

use crate::error::{Error, Result};
use crate::output::write_atomically;
use crate::robot::Robot;

pub use scene::{FRAME_ROTATION_QUANTUM, frame_length_quantum, world_frame_index, world_frames};
pub use summary::{RunSummary, nearest_rank_percentile};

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
}

/// One controller's trajectory, one entry per control step.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSeries {
    /// Controller name (`pinv`, `projection`, `qp`, ...), shown in legends and the selector.
    pub controller: String,
    /// Time of each step (s), increasing.
    pub t_s: Vec<f64>,
    /// Joint values at each step (rad / length unit), `robot.dof()` per step.
    pub q: Vec<Vec<f64>>,
    /// Joint rates at each step (rad/s / length unit per s), `robot.dof()` per step.
    pub qd: Vec<Vec<f64>>,
    /// Manipulability `w = sqrt(det(J Jᵀ))` at each step (length³).
    pub manipulability: Vec<f64>,
    /// Tool-point position error at each step (length unit, ≥ 0).
    pub pos_err: Vec<f64>,
    /// Wall time of each step's controller work (µs, ≥ 0).
    pub solve_us: Vec<f64>,
    /// The time-optimal smoothed version of the trajectory, when one was made; drawn dashed
    /// on the joint charts.
    pub smoothed: Option<JointTrajectory>,
}

/// Joint values and rates on a time grid of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    /// Time of each sample (s), increasing.
    pub t_s: Vec<f64>,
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
    let page = render_html(input)?;
    write_atomically(path, |out| {
        out.write_all(page.as_bytes())
            .map_err(|source| Error::Io { path: path.to_path_buf(), action: "cannot write", source })
    })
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
        Ok(())
    }
}

impl RunSeries {
    /// Number of steps.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the run has no step.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    fn validate(&self, robot: &Robot) -> Result<()> {
        let what = format!("report run `{}`", self.controller);
        if self.is_empty() {
            return Err(invalid(&what, "has no steps"));
        }
        check_time(&what, "t_s", &self.t_s)?;
        check_joint_rows(&what, "q", &self.q, self.len(), robot.dof())?;
        check_joint_rows(&what, "qd", &self.qd, self.len(), robot.dof())?;
        for (field, values) in
            [("manipulability", &self.manipulability), ("pos_err", &self.pos_err), ("solve_us", &self.solve_us)]
        {
            check_column(&what, field, values, self.len())?;
            if let Some(step) = values.iter().position(|&v| v < 0.0) {
                return Err(invalid(&format!("{what} {field}[{step}]"), "is negative"));
            }
        }
        if let Some(smoothed) = &self.smoothed {
            let what = format!("{what} smoothed");
            if smoothed.t_s.is_empty() {
                return Err(invalid(&what, "has no samples"));
            }
            check_time(&what, "t_s", &smoothed.t_s)?;
            check_joint_rows(&what, "q", &smoothed.q, smoothed.t_s.len(), robot.dof())?;
            check_joint_rows(&what, "qd", &smoothed.qd, smoothed.t_s.len(), robot.dof())?;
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
