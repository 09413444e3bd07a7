//! The alternatives of a `[start] choose = "best_run"` rule: which candidate starts there were,
//! what each one's run gave per controller, which was chosen and what that gains over the
//! greedy `max_manipulability` start. The input is plain data ([`StartChoice`], one per
//! controller, carried by [`super::ReportInput::starts`]); this module writes the console
//! lines of `run` and `compare` ([`starts_text`]) and the "Starts" section of `report.md` and
//! `report.html`.

use std::fmt::Write as _;

use super::format::{figure, markdown_escape as escape, time};
use crate::error::{Error, Result};
use crate::robot::Robot;
use crate::svg;

/// How the `best_run` start rule chose one controller's start: every candidate start with
/// what its run gave, and which one was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct StartChoice {
    /// The controller the candidates were run with.
    pub controller: String,
    /// Every candidate start and its run, in the order shown (the greedy one first).
    pub candidates: Vec<StartOption>,
    /// The index of the chosen candidate in [`Self::candidates`].
    pub chosen: usize,
    /// The index of the greedy (`max_manipulability`) candidate in [`Self::candidates`].
    pub greedy: usize,
    /// How much larger the chosen run's min w is than the greedy run's (length³); `None` when
    /// the greedy run does not follow the seam.
    pub gain_over_greedy: Option<f64>,
}

/// One candidate start and what its run gave.
#[derive(Debug, Clone, PartialEq)]
pub struct StartOption {
    /// The candidate's name (its branch).
    pub label: String,
    /// Manipulability at the start (length³).
    pub start_manipulability: f64,
    /// The run's figures, or a short account of why it did not follow the seam.
    pub run: std::result::Result<StartRunFigures, String>,
}

/// The figures of a candidate's run that followed the seam.
#[derive(Debug, Clone, PartialEq)]
pub struct StartRunFigures {
    /// Smallest manipulability along the run (length³).
    pub min_manipulability: f64,
    /// The step of [`Self::min_manipulability`].
    pub min_step: usize,
    /// Its time (s).
    pub min_time: f64,
    /// Largest tool-point position error (length unit).
    pub max_position_error: f64,
    /// Largest tool orientation error (rad).
    pub max_orientation_error: f64,
    /// Duration of the smoothed run (s), when it was smoothed.
    pub smoothed_duration: Option<f64>,
    /// Whether smoothing was tried and failed.
    pub smoothing_failed: bool,
    /// The run bounds it breaks, in words (a joint limit passed, the downhand bound not held),
    /// when it breaks any; such a run ranks below every run that holds them.
    pub broken_bound: Option<String>,
}

impl StartChoice {
    /// Checks that the chosen and greedy indices name candidates.
    pub(super) fn validate(&self) -> Result<()> {
        for (field, index) in [("chosen", self.chosen), ("greedy", self.greedy)] {
            if index >= self.candidates.len() {
                return Err(Error::InvalidInput {
                    what: format!("report starts of `{}` {field}", self.controller),
                    reason: format!("is candidate {index} of {}", self.candidates.len()),
                });
            }
        }
        Ok(())
    }

    fn chosen_run(&self) -> Option<&StartOption> {
        self.candidates.get(self.chosen)
    }
}

/// The lines `run` prints for one controller's selection: why the chosen start was chosen,
/// then one line per candidate (branch, start w, min w of the run or why it failed).
pub fn starts_text(robot: &Robot, selection: &StartChoice) -> String {
    let unit = robot.length_unit.symbol();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: start chosen by best_run from {} candidates: {}",
        selection.controller,
        selection.candidates.len(),
        why_chosen(robot, selection)
    );
    let width = selection.candidates.iter().map(|run| run.label.len()).max().unwrap_or(0);
    for (i, run) in selection.candidates.iter().enumerate() {
        let outcome = match &run.run {
            Ok(figures) => format!(
                "run min w {:.4} {unit}^3 at step {}{}",
                figures.min_manipulability,
                figures.min_step,
                figures.broken_bound.as_ref().map_or_else(String::new, |broken| format!("; breaks {broken}"))
            ),
            Err(failure) => format!("failed: {failure}"),
        };
        let mark = match (i == selection.chosen, i == selection.greedy) {
            (true, true) => "  <- chosen (also the greedy start)",
            (true, false) => "  <- chosen",
            (false, true) => "  (greedy start)",
            (false, false) => "",
        };
        let _ = writeln!(
            out,
            "  candidate {:<width$}  start w {:>10.4}  {outcome}{mark}",
            run.label, run.start_manipulability
        );
    }
    out
}

/// Why the chosen start won, and by how much over the greedy one.
fn why_chosen(robot: &Robot, selection: &StartChoice) -> String {
    let unit = robot.length_unit.symbol();
    let (Some(chosen), Some(greedy)) = (selection.chosen_run(), selection.candidates.get(selection.greedy)) else {
        return String::from("no candidate chosen");
    };
    let followers = selection.candidates.iter().filter(|run| run.run.is_ok()).count();
    let holders =
        selection.candidates.iter().filter(|run| run.run.as_ref().is_ok_and(|f| f.broken_bound.is_none())).count();
    let min_w = chosen.run.as_ref().map_or(f64::NAN, |f| f.min_manipulability);
    let among = if holders == followers {
        format!("the {followers} that follow the seam")
    } else if holders > 0 {
        format!("the {holders} of {followers} following the seam that hold every limit and bound")
    } else {
        format!("the {followers} that follow the seam, all of which break a limit or bound")
    };
    let mut why = format!("{}, whose run has the largest min w ({min_w:.4} {unit}^3) of {among}", chosen.label);
    if selection.chosen == selection.greedy {
        why.push_str("; it is also the greedy (max_manipulability) start");
        return why;
    }
    match selection.gain_over_greedy {
        Some(gain) => {
            let _ = write!(
                why,
                "; {gain:+.4} {unit}^3 ({}) over the greedy max_manipulability start {}",
                relative(gain, min_w - gain),
                greedy.label
            );
        }
        None => {
            let _ = write!(why, "; the greedy max_manipulability start {} does not follow the seam", greedy.label);
        }
    }
    why
}

/// `gain` relative to `base`, as a signed percentage.
fn relative(gain: f64, base: f64) -> String {
    if base > 0.0 { format!("{:+.2} %", 100.0 * gain / base) } else { String::from("from 0") }
}

/// The "Starts" table, built once for both documents: an introduction, the column headings,
/// one row per candidate start and controller (cells, and whether that start was chosen), and
/// one note per controller on what the chosen start gains.
struct StartsTable {
    introduction: String,
    headings: Vec<String>,
    rows: Vec<(Vec<String>, bool)>,
    notes: Vec<String>,
}

impl StartsTable {
    fn new(robot: &Robot, selections: &[StartChoice]) -> Option<Self> {
        let first = selections.first()?;
        let unit = robot.length_unit.symbol();
        let introduction = format!(
            "The start rule is `best_run`: the seam is planned from each of the {} candidate starts with each controller, and the start whose run follows the seam with the largest min w is kept, runs that pass a joint limit or break the downhand bound ranking below those that hold them (ties: the shorter smoothed duration). The first candidate is the greedy `max_manipulability` start.",
            first.candidates.len()
        );
        let headings = [
            "start".to_string(),
            format!("w at start ({unit}³)"),
            "controller".to_string(),
            format!("min w ({unit}³)"),
            "at step (t s)".to_string(),
            format!("max position error ({unit})"),
            "max orientation error (rad)".to_string(),
            "smoothed duration (s)".to_string(),
            String::new(),
        ];
        let mut rows = Vec::new();
        for (i, candidate) in first.candidates.iter().enumerate() {
            for selection in selections {
                let Some(run) = selection.candidates.get(i) else { continue };
                let mut cells = vec![candidate.label.clone(), figure(candidate.start_manipulability), selection.controller.clone()];
                cells.extend(row_figures(run));
                let chosen = i == selection.chosen;
                let broken = run.run.as_ref().ok().and_then(|f| f.broken_bound.as_ref());
                cells.push(match (chosen, broken) {
                    (true, None) => "chosen".to_string(),
                    (true, Some(broken)) => format!("chosen; breaks {broken}"),
                    (false, Some(broken)) => format!("breaks {broken}"),
                    (false, None) => String::new(),
                });
                rows.push((cells, chosen));
            }
        }
        let notes = selections
            .iter()
            .map(|selection| format!("{}: {}.", selection.controller, why_chosen(robot, selection).replace("^3", "³")))
            .collect();
        Some(Self { introduction, headings: headings.to_vec(), rows, notes })
    }
}

/// The "Starts" section of `report.md`: one row per candidate start and controller (min w,
/// where it falls, tracking error, smoothed duration), then per controller which start was
/// chosen and what it gains over the greedy one. Empty when there is no selection.
pub(super) fn starts_markdown(robot: &Robot, selections: &[StartChoice]) -> String {
    let Some(table) = StartsTable::new(robot, selections) else {
        return String::new();
    };
    let mut md = format!("## Starts\n\n{}\n\n", escape(&table.introduction));
    let headings: Vec<String> = table.headings.iter().map(|h| escape(h)).collect();
    let _ = writeln!(md, "| {} |", headings.join(" | "));
    let _ = writeln!(md, "| --- | ---: | --- |{} --- |", " ---: |".repeat(table.headings.len() - 4));
    for (cells, chosen) in &table.rows {
        let mut cells: Vec<String> = cells.iter().map(|c| escape(c)).collect();
        if *chosen && let Some(last) = cells.last_mut() {
            *last = format!("**{last}**");
        }
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    md.push('\n');
    for note in &table.notes {
        let _ = writeln!(md, "- {}", escape(note));
    }
    md.push('\n');
    md
}

/// The same section for `report.html`: a `<section id="starts">` to place in the page's main
/// column. Empty when there is no selection.
pub(super) fn starts_html(robot: &Robot, selections: &[StartChoice]) -> String {
    let Some(table) = StartsTable::new(robot, selections) else {
        return String::new();
    };
    let mut html = format!(
        "<section id=\"starts\">\n<h2>Starts</h2>\n<p>{}</p>\n<table class=\"summary\">\n<thead><tr>",
        svg::escape(&table.introduction)
    );
    for heading in &table.headings {
        let _ = write!(html, "<th>{}</th>", svg::escape(heading));
    }
    html.push_str("</tr></thead>\n<tbody>\n");
    for (cells, chosen) in &table.rows {
        html.push_str(if *chosen { "<tr class=\"chosen\">" } else { "<tr>" });
        for cell in cells {
            let _ = write!(html, "<td>{}</td>", svg::escape(cell));
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</tbody>\n</table>\n<ul>\n");
    for note in &table.notes {
        let _ = writeln!(html, "<li>{}</li>", svg::escape(note));
    }
    html.push_str("</ul>\n</section>\n");
    html
}

/// The cells from min w to the smoothed duration of one candidate's run.
fn row_figures(run: &StartOption) -> Vec<String> {
    match &run.run {
        Ok(f) => {
            let duration = match (f.smoothed_duration, f.smoothing_failed) {
                (Some(d), _) => time(d),
                (None, true) => String::from("failed"),
                (None, false) => String::from("–"),
            };
            vec![
                figure(f.min_manipulability),
                format!("{} ({})", f.min_step, time(f.min_time)),
                figure(f.max_position_error),
                figure(f.max_orientation_error),
                duration,
            ]
        }
        Err(failure) => {
            let dash = || String::from("–");
            vec![failure.clone(), dash(), dash(), dash(), dash()]
        }
    }
}
