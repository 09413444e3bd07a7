//! `report.md`: the table of figures, a paragraph per controller on what happened, and how
//! they compare, then the input's "Starts" and "Best possible min w" sections when it has
//! them, as Markdown (GitHub-flavoured tables).

use std::fmt::Write as _;
use std::path::Path;

use super::format::markdown_escape as escape;
use super::narrative::Narrative;
use super::cells::Row;
use super::table::FigureTable;
use super::{ReportInput, RunSummary, subtitle, write_document};
use crate::error::Result;

/// The Markdown report for `input`. Fails, like [`super::render_html`], when the input is
/// inconsistent.
pub fn render_markdown(input: &ReportInput<'_>) -> Result<String> {
    input.validate()?;
    let summaries: Vec<RunSummary> = input.runs.iter().map(|run| RunSummary::of(run, input.robot)).collect();
    let table = FigureTable::new(input, &summaries);
    let narrative = Narrative::new(input, &summaries);
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", escape(&input.title));
    let _ = writeln!(md, "{}\n", escape(&subtitle(input)));
    let _ = writeln!(
        md,
        "Angles of revolute joints are in degrees (deg/s for rates); \"step\" is the record index k, at t = k·dt. Limits count as exceeded beyond 1e-9 of their size. Solve times are wall-clock and differ from run to run; every other figure is reproducible.\n"
    );
    md.push_str("## Figures\n\n");
    let _ = write!(md, "| figure |");
    for controller in &table.controllers {
        let _ = write!(md, " {} |", escape(controller));
    }
    md.push_str("\n| --- |");
    md.push_str(&" ---: |".repeat(table.controllers.len()));
    md.push('\n');
    for row in &table.rows {
        match row {
            Row::Section(title) => {
                let _ = writeln!(md, "| **{}** |{}", escape(title), " |".repeat(table.controllers.len()));
            }
            Row::Figure { label, cells, .. } => {
                let _ = write!(md, "| {} |", escape(label));
                for cell in cells {
                    let text = escape(&cell.text);
                    if cell.bad {
                        let _ = write!(md, " **{text}** |");
                    } else {
                        let _ = write!(md, " {text} |");
                    }
                }
                md.push('\n');
            }
        }
    }
    md.push_str("\n## What happened\n\n");
    for (run, paragraph) in input.runs.iter().zip(&narrative.runs) {
        let _ = writeln!(md, "**{}.** {}\n", escape(&run.controller), escape(paragraph));
    }
    if !narrative.comparison.is_empty() {
        let _ = writeln!(md, "## Comparison\n\n{}\n", escape(&narrative.comparison));
    }
    let _ = writeln!(md, "{}", escape(&narrative.timing));
    md.push_str(&super::starts::starts_markdown(input.robot, &input.starts));
    if let Some(bound) = &input.bound {
        md.push_str(&super::bound::markdown_section(bound, input.robot.length_unit.symbol(), &input.runs));
    }
    Ok(md)
}

/// Writes [`render_markdown`]'s report to `path` atomically: on failure `path` is left as it
/// was.
pub fn write_markdown(path: &Path, input: &ReportInput<'_>) -> Result<()> {
    write_document(path, &render_markdown(input)?)
}
