//! The best possible min w beside the runs: the global programme's bracket for the problem's
//! start rule (and for a free start), as lines for the console, a section of `report.md`, and
//! a section of `report.html` with a manipulability chart that draws the bracket.
//!
//! The input is plain data, [`BoundFigures`], carried by [`super::ReportInput::bound`]: the
//! report shows the section when it is there ([`markdown_section`] closes `report.md`,
//! [`html_section`] closes the page's main column).

use std::fmt::Write as _;

use super::RunSeries;
use super::charts::{WIDE, run_series};
use crate::error::{Error, Result};
use crate::svg::{Band, LineChart, ScaleKind, escape};

/// The best possible min w of a problem's start rule and, when computed, of a free start: the
/// global programme's bracket, as the report shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundFigures {
    /// The start rule the bracket is for, as a phrase ("start tilt 0.0000 deg, any branch").
    pub start_rule: String,
    /// Lower end of the bracket: the min w of a path that exists (length³).
    pub lower: f64,
    /// Upper end: no path has a larger min w (length³).
    pub upper: f64,
    /// The finest grid's tilt step (deg).
    pub grid_deg: f64,
    /// Why the refinement stopped, as a phrase.
    pub stopped: String,
    /// The bracket with the start tilt free (`tilt = "any"`), when computed.
    pub free: Option<FreeStartBound>,
}

/// The bracket of a free start (any tilt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeStartBound {
    /// Lower end (length³).
    pub lower: f64,
    /// Upper end (length³).
    pub upper: f64,
    /// The start tilt of the path that reaches the lower end (rad).
    pub start_tilt: f64,
}

impl BoundFigures {
    /// Checks that the brackets are finite, ordered and that the upper end is positive.
    pub(super) fn validate(&self) -> Result<()> {
        let brackets = [Some(("bound", self.lower, self.upper)), self.free.map(|f| ("free-start bound", f.lower, f.upper))];
        for (what, lower, upper) in brackets.into_iter().flatten() {
            if !(lower.is_finite() && upper.is_finite() && lower <= upper && upper > 0.0) {
                return Err(Error::InvalidInput {
                    what: format!("report {what}"),
                    reason: format!("[{lower}, {upper}] is not a finite bracket with a positive upper end"),
                });
            }
        }
        if !self.grid_deg.is_finite() || self.free.is_some_and(|f| !f.start_tilt.is_finite()) {
            return Err(Error::InvalidInput { what: "report bound".into(), reason: "grid step or start tilt is not finite".into() });
        }
        Ok(())
    }
}

/// The smallest manipulability of a run (length³).
fn min_w(run: &RunSeries) -> f64 {
    run.manipulability.iter().copied().fold(f64::INFINITY, f64::min)
}

/// One statement per line: the bracket, what each run reaches of it, what a free start gains
/// (lengths in `unit`, the length unit's symbol).
pub fn lines(bound: &BoundFigures, unit: &str, runs: &[RunSeries]) -> Vec<String> {
    let mut out = vec![format!(
        "best possible min w for this start ({}): {:.2}–{:.2} {unit}^3 (grid {} deg, {})",
        bound.start_rule, bound.lower, bound.upper, bound.grid_deg, bound.stopped
    )];
    for run in runs {
        out.push(format!("{} reaches {:.1} % of it (min w {:.2} {unit}^3)", run.controller, 100.0 * min_w(run) / bound.upper, min_w(run)));
    }
    if let Some(free) = bound.free {
        out.push(format!(
            "a free start (any tilt) allows {:.2}–{:.2} {unit}^3: {:+.1} % over this start (start at tilt {:.2} deg)",
            free.lower,
            free.upper,
            100.0 * (free.lower / bound.upper - 1.0),
            free.start_tilt.to_degrees()
        ));
    }
    out
}

/// The `report.md` section: a heading and a two-column table of [`lines`].
pub(super) fn markdown_section(bound: &BoundFigures, unit: &str, runs: &[RunSeries]) -> String {
    let mut md = String::from("\n## Best possible min w (global programme)\n\n| | |\n| --- | --- |\n");
    for line in lines(bound, unit, runs) {
        let line = line.replace("^3", "³");
        let (head, rest) = line.split_once(": ").map_or((line.as_str(), ""), |(h, r)| (h, r));
        let _ = writeln!(md, "| {} | {} |", head.replace('|', "\\|"), rest.replace('|', "\\|"));
    }
    md
}

/// The `report.html` section: [`lines`] as a table, and every run's manipulability against
/// time with the brackets drawn as shaded bands.
pub(super) fn html_section(bound: &BoundFigures, unit: &str, runs: &[RunSeries]) -> String {
    let mut html = String::from("<section id=\"best-possible\"><h2>Best possible min w (global programme)</h2><table>");
    for line in lines(bound, unit, runs) {
        let _ = write!(html, "<tr><td>{}</td></tr>", escape(&line.replace("^3", "³")));
    }
    html.push_str("</table>");
    html.push_str(&chart(bound, unit, runs));
    html.push_str("</section>\n");
    html
}

/// The chart of [`html_section`]: every run's manipulability with the start rule's bracket
/// (and a free start's, when computed) as reference bands.
fn chart(bound: &BoundFigures, unit: &str, runs: &[RunSeries]) -> String {
    let name = String::from("best possible min w");
    let mut bands = vec![Band { lo: bound.lower, hi: bound.upper, name: name.clone(), label: "this start".into() }];
    if let Some(free) = bound.free {
        bands.push(Band { lo: free.lower, hi: free.upper, name, label: "free start".into() });
    }
    LineChart {
        id: "chart-best-possible".into(),
        title: "Manipulability against the best possible min w".into(),
        x_title: "time (s)".into(),
        y_title: format!("w ({unit}³)"),
        size: WIDE,
        y_scale: ScaleKind::Linear,
        y_from_zero: true,
        y_min_span: 0.0,
        series: run_series(runs, |run| run.manipulability.clone()),
        limits: Vec::new(),
        bands,
        notes: Vec::new(),
    }
    .render()
}
