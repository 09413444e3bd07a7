//! The report's downhand figures: the torch's angle to gravity along each run against the
//! `[downhand]` bound (see [`crate::downhand`]): whether and when the run reached the bound,
//! whether it held it, and the steps that ended outside it without approaching it.

use super::cells::{Cell, NOT_APPLICABLE, Row};
use super::format::{figure, join_and, steps, time};
use super::{RunSeries, RunSummary};
use crate::downhand::{DownhandStep, HOLD_TOLERANCE};
use crate::error::{Error, Result};

/// A run's angle between the torch axis and gravity, with the bound it was held to.
#[derive(Debug, Clone, PartialEq)]
pub struct DownhandSeries {
    /// The bound `max_angle_deg`, in rad.
    pub max_angle: f64,
    /// Unit gravity in the 3-D view's world frame ([`super::world_frame_index`]).
    pub gravity: [f64; 3],
    /// The angle at each record (rad, in `[0, π]`), one per record of the run.
    pub angle: Vec<f64>,
}

/// The downhand figures of one run (angles in rad, steps as record indices).
#[derive(Debug, Clone, PartialEq)]
pub struct DownhandSummary {
    /// The bound (rad).
    pub max_angle: f64,
    /// The angle at the first and the last record.
    pub start_angle: f64,
    /// See [`Self::start_angle`].
    pub end_angle: f64,
    /// The smallest angle, and its record.
    pub min_angle: (usize, f64),
    /// The first record within the bound (and [`HOLD_TOLERANCE`]), if any.
    pub reached_step: Option<usize>,
    /// The first record past the bound after it was reached, if any.
    pub left_step: Option<usize>,
    /// The largest angle from the first record within the bound on, and its record.
    pub worst_after_reaching: Option<(usize, f64)>,
    /// Steps ending outside the bound while approaching it ([`DownhandStep::Reaching`]).
    pub reaching_steps: usize,
    /// Steps ending outside the bound without approaching it ([`DownhandStep::Exceeded`]).
    pub exceeded_steps: Vec<usize>,
}

impl DownhandSummary {
    /// The figures of `series`, which must be non-empty.
    pub fn of(series: &DownhandSeries) -> Self {
        let angle = &series.angle;
        let bound = series.max_angle;
        let (reached_step, left_step) = crate::downhand::reached_and_left(angle, bound);
        let worst_after_reaching = reached_step.map(|first| {
            (first..angle.len()).fold((first, angle[first]), |worst, k| if angle[k] > worst.1 { (k, angle[k]) } else { worst })
        });
        let classified: Vec<DownhandStep> =
            angle.windows(2).map(|pair| DownhandStep::of(pair[0], pair[1], bound)).collect();
        let min_angle = angle.iter().copied().enumerate().fold((0, f64::INFINITY), |m, (k, a)| if a < m.1 { (k, a) } else { m });
        Self {
            max_angle: bound,
            start_angle: angle[0],
            end_angle: angle[angle.len() - 1],
            min_angle,
            reached_step,
            left_step,
            worst_after_reaching,
            reaching_steps: classified.iter().filter(|&&s| s == DownhandStep::Reaching).count(),
            exceeded_steps: (0..classified.len()).filter(|&k| classified[k] == DownhandStep::Exceeded).collect(),
        }
    }

    /// Whether the run reached the bound and never left it.
    pub fn held(&self) -> bool {
        self.reached_step.is_some() && self.left_step.is_none()
    }
}

impl DownhandSeries {
    /// Checks that there is one finite angle in `[0, π]` per record, and a finite bound.
    pub(super) fn validate(&self, what: &str, records: usize) -> Result<()> {
        let invalid = |field: String, reason: String| Error::InvalidInput { what: format!("{what} {field}"), reason };
        if self.angle.len() != records {
            return Err(invalid("gravity_angle".into(), format!("has {} values for {records} steps", self.angle.len())));
        }
        if let Some(k) = self.angle.iter().position(|a| !(0.0..=std::f64::consts::PI).contains(a)) {
            return Err(invalid(format!("gravity_angle[{k}]"), "is not an angle in [0, pi]".into()));
        }
        let length = self.gravity.iter().map(|g| g * g).sum::<f64>().sqrt();
        if !(self.max_angle.is_finite() && (length - 1.0).abs() < 1e-9) {
            return Err(invalid("downhand".into(), "needs a finite bound and a unit gravity".into()));
        }
        Ok(())
    }
}

fn degrees(angle: f64) -> String {
    figure(angle.to_degrees())
}

/// The table's downhand section, when any run has one.
pub(super) fn table_rows(summaries: &[RunSummary]) -> Vec<Row> {
    let Some(bound) = summaries.iter().find_map(|s| s.downhand.as_ref()).map(|d| d.max_angle) else {
        return Vec::new();
    };
    let mut rows = vec![Row::Section(DOWNHAND_SECTION)];
    let mut row = |label: String, cell: &dyn Fn(&DownhandSummary) -> Cell| {
        let cells = summaries
            .iter()
            .map(|s| s.downhand.as_ref().map_or_else(|| Cell { text: NOT_APPLICABLE.into(), bad: false }, cell))
            .collect();
        rows.push(Row::Figure { label, cells, timing: false });
    };
    let good = |text: String| Cell { text, bad: false };
    row("bound (deg)".into(), &|d| good(degrees(d.max_angle)));
    row("angle at start (deg)".into(), &|d| good(degrees(d.start_angle)));
    row("first step within the bound".into(), &|d| match d.reached_step {
        Some(k) => good(k.to_string()),
        None => Cell { text: "never".into(), bad: true },
    });
    row("max angle once within (deg)".into(), &|d| match d.worst_after_reaching {
        Some((_, worst)) => Cell { text: degrees(worst), bad: worst > bound + HOLD_TOLERANCE },
        None => good(NOT_APPLICABLE.into()),
    });
    row("angle at end (deg)".into(), &|d| good(degrees(d.end_angle)));
    row("steps ending outside, approaching".into(), &|d| good(d.reaching_steps.to_string()));
    row("steps ending outside, not approaching".into(), &|d| Cell {
        text: d.exceeded_steps.len().to_string(),
        bad: !d.exceeded_steps.is_empty(),
    });
    row("held the bound".into(), &|d| Cell { text: if d.held() { "yes" } else { "no" }.into(), bad: !d.held() });
    rows
}

/// The heading of the table's downhand section.
const DOWNHAND_SECTION: &str = "Downhand: torch axis to gravity";

/// What the run did to the torch's angle to gravity, for its paragraph.
pub(super) fn run_sentence(run: &RunSeries, summary: &RunSummary) -> Option<String> {
    let d = summary.downhand.as_ref()?;
    let at = |k: usize| format!("step {k}, t = {} s", time(run.t_s[k]));
    let start = format!("The torch starts {}° off gravity (bound {}°)", degrees(d.start_angle), degrees(d.max_angle));
    let mut text = match (d.reached_step, d.left_step, d.worst_after_reaching) {
        (None, _, _) => format!(
            "{start} and never reaches the bound: it comes closest at {}° ({}) and ends {}° off.",
            degrees(d.min_angle.1),
            at(d.min_angle.0),
            degrees(d.end_angle)
        ),
        (Some(0), None, Some((_, worst))) => format!("{start}, within it, and stays within it (at most {}°).", degrees(worst)),
        (Some(k), None, Some((_, worst))) => {
            format!("{start}; it reaches the bound at {} and holds it to the end (at most {}°).", at(k), degrees(worst))
        }
        (Some(k), Some(left), worst) => {
            let (worst_step, worst) = worst.unwrap_or((left, f64::NAN));
            format!(
                "{start}; it reaches the bound at {} but leaves it at {}, up to {}° ({}), and ends {}° off.",
                at(k),
                at(left),
                degrees(worst),
                at(worst_step),
                degrees(d.end_angle)
            )
        }
        (Some(_), None, None) => start,
    };
    if let Some(&first) = d.exceeded_steps.first() {
        text.push_str(&format!(
            " {} end outside the bound without approaching it (first at {}, {}° off).",
            capitalised(&steps(d.exceeded_steps.len())),
            at(first),
            degrees(run.downhand.as_ref().map_or(f64::NAN, |s| s.angle[first + 1]))
        ));
    }
    Some(text)
}

fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| c.to_uppercase().chain(chars).collect())
}

/// Who held the bound and who did not, for the comparison paragraph.
pub(super) fn comparison_sentence(runs: &[RunSeries], summaries: &[RunSummary]) -> Option<String> {
    let bound = summaries.iter().find_map(|s| s.downhand.as_ref())?.max_angle;
    let mut held = Vec::new();
    let mut not_held = Vec::new();
    for (run, summary) in runs.iter().zip(summaries) {
        let Some(d) = &summary.downhand else { continue };
        if d.held() {
            held.push(run.controller.clone());
        } else if d.reached_step.is_none() {
            not_held.push(format!("{} (never within it, closest {}°)", run.controller, degrees(d.min_angle.1)));
        } else {
            let worst = d.worst_after_reaching.map_or(f64::NAN, |w| w.1);
            not_held.push(format!("{} (reaches it, then up to {}°)", run.controller, degrees(worst)));
        }
    }
    let list = |names: &[String]| if names.is_empty() { "none".to_string() } else { join_and(names) };
    Some(format!("Downhand bound {}°: held by {}; not held by {}.", degrees(bound), list(&held), list(&not_held)))
}

/// The HTML section with the chart, when there is one.
pub(super) fn html_section(chart: Option<&String>) -> String {
    chart.map_or_else(String::new, |chart| {
        format!(
            "<section id=\"downhand\">\n<p class=\"hint\">The angle between the torch axis and gravity (the 3-D view draws gravity as a violet arrow at the torch); above the dotted bound (the hatched side) the weld is not downhand.</p>\n{chart}\n</section>\n"
        )
    })
}
