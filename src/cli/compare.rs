//! `rp-planner compare`: every controller on the same problem (or on every problem of a
//! directory), the CSVs `run` writes, and the comparison as `report.md` and `report.html`.
//!
//! A controller that loses the seam is a finding, not a reason to write nothing: its run is
//! reported up to the failing step, marked failed, and the command exits with
//! [`CONTROLLER_FAILED`] after writing everything. Only bad input refuses the comparison
//! (exit 1).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use rp_planner::export::{ExportFormat, export_files};
use rp_planner::output::{OutputFile, OutputSet, check_output_dir};
use rp_planner::Problem;
use rp_planner::pipeline::{RunOptions, run_controller};
use rp_planner::report::{
    ReportInput, RunSummary, StartChoice, StartOption, StartRunFigures, bound_lines, render_html, render_markdown, starts_text,
};
use rp_planner::start_rule::{CandidateSmoothing, StartSelection};
use rp_planner::trajectory::ControllerRun;

use super::progress::StepProgress;
use super::summary::{run_text, step_text};

/// Arguments of `rp-planner compare`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit status: 0 every report written, every controller followed the seam; \
3 every report written, but a controller lost the seam (marked FAILED in the report, with what blocked it); \
1 bad input or an error, nothing written.")]
pub struct CompareArgs {
    /// Problem file (TOML) with [seam] and [start].
    #[arg(required_unless_present = "all", conflicts_with = "all")]
    problem: Option<PathBuf>,
    /// Compare every problem file (`*.toml`) in DIR that has a [seam], each into OUT/<file stem>/.
    #[arg(long, value_name = "DIR")]
    all: Option<PathBuf>,
    /// Directory for the CSVs, `report.md` and `report.html` (created if needed).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Skip the jerk-limited smoothing (no `<controller>_smoothed.csv`, no smoothing figures).
    #[arg(long)]
    no_smooth: bool,
    /// Also write each smoothed trajectory for a robot controller (`ros-json`:
    /// `<controller>_smoothed.json`, a ROS JointTrajectory).
    #[arg(long, value_enum, conflicts_with = "no_smooth")]
    export: Option<ExportFormat>,
    /// Also run the `global` controller, and show the best possible min w (the global
    /// programme's bracket, for the start rule and for a free start); takes seconds to minutes.
    #[arg(long)]
    global: bool,
}

/// Exit status of `compare` when every report was written but at least one controller failed
/// (lost the seam) on at least one problem.
pub const CONTROLLER_FAILED: u8 = 3;

/// The error `compare` returns after writing its reports when a controller failed; `main`
/// exits with [`CONTROLLER_FAILED`] for it.
#[derive(Debug)]
pub struct ControllersFailed {
    /// `problem: controller at step k`, one per failed run.
    pub runs: Vec<String>,
}

impl std::fmt::Display for ControllersFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "reports written, but {} run{} lost the seam: {} (see the reports)",
            self.runs.len(),
            if self.runs.len() == 1 { "" } else { "s" },
            self.runs.join(", ")
        )
    }
}

impl std::error::Error for ControllersFailed {}

/// One problem's comparison, rendered and ready to write.
struct Rendered {
    dir: PathBuf,
    files: Vec<OutputFile>,
    /// The console summary of its runs.
    console: String,
}

/// Runs `compare`: every problem, controller, smoothing and report is computed and rendered
/// before any file is written, and all files are written as one [`OutputSet`], so a refused
/// comparison leaves no file behind. A controller that fails part-way is reported (see the
/// module docs), and then the result is [`ControllersFailed`].
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    check_output_dir(&args.out)?;
    let jobs: Vec<(Problem, PathBuf)> = match (&args.problem, &args.all) {
        (Some(path), None) => vec![(Problem::from_file(path)?, args.out.clone())],
        (None, Some(dir)) => problems_with_seam(dir)?
            .into_iter()
            .map(|(stem, problem)| (problem, args.out.join(stem)))
            .collect(),
        _ => anyhow::bail!("give either PROBLEM or --all DIR"),
    };
    for (problem, _) in &jobs {
        super::warn_about(problem);
    }
    let kinds = super::bound::compare_kinds(args.global);
    let steps = |problem: &Problem| problem.seam.as_ref().map_or(0, |seam| seam.step_count() as u64 + 1);
    let progress = StepProgress::new(jobs.iter().map(|(problem, _)| steps(problem) * kinds.len() as u64).sum())?;
    let mut rendered = Vec::with_capacity(jobs.len());
    let mut failed = Vec::new();
    // A `best_run` start is chosen per controller, every candidate smoothed for the table.
    let options = RunOptions { smooth: !args.no_smooth, candidates: CandidateSmoothing::All };
    for (problem, dir) in &jobs {
        let name = problem.origin.file_name();
        let run_problem = problem.run_problem()?;
        let mut runs: Vec<ControllerRun> = Vec::with_capacity(kinds.len());
        let mut selections = Vec::new();
        for &kind in &kinds {
            let label = format!("{name}: {kind}");
            let outcome = run_controller(&run_problem, kind, options, &mut progress.stages(&label))?;
            match (&outcome.run.failure, outcome.error) {
                (Some(failure), _) => failed.push(format!("{name}: {kind} at step {}", failure.step)),
                // A complete run whose smoothing fails refuses the comparison.
                (None, Some(error)) => return Err(error.into()),
                (None, None) => {}
            }
            selections.extend(outcome.selection);
            runs.push(outcome.run);
            progress.finish_run(steps(problem));
        }
        let bounds = if args.global {
            progress.say(format!("{name}: best possible min w"));
            Some(super::bound::compare_bounds(&run_problem)?)
        } else {
            None
        };
        progress.say(format!("{name}: report"));
        rendered.push(render(problem, &runs, &selections, dir, args.export, bounds.as_ref())?);
    }
    progress.clear();

    // Every problem's files land together or not at all.
    let mut outputs = OutputSet::new();
    for job in &mut rendered {
        outputs.write_files(&job.dir, std::mem::take(&mut job.files));
    }
    super::signals::commit(outputs)?;
    for job in &rendered {
        print!("{}", job.console);
        println!("report: {} and {}", job.dir.join("report.md").display(), job.dir.join("report.html").display());
    }
    if failed.is_empty() { Ok(()) } else { Err(ControllersFailed { runs: failed }.into()) }
}

/// The CSVs, the exports and both reports of one problem's runs (with the start candidates
/// and, under `--global`, the best possible min w).
fn render(
    problem: &Problem,
    runs: &[ControllerRun],
    selections: &[StartSelection],
    dir: &Path,
    export: Option<ExportFormat>,
    bounds: Option<&super::bound::CompareBounds>,
) -> anyhow::Result<Rendered> {
    let seam = problem.seam.as_ref().with_context(|| format!("{}: a report compares runs along a [seam]", problem.origin.display_name()))?;
    let title = format!("Controller comparison: {}", problem.origin.file_name());
    let mut input = ReportInput::for_seam(title, &problem.robot, seam, runs);
    input.starts = selections.iter().map(start_choice).collect();
    input.bound = bounds.map(super::bound::report_figures);
    let mut files = Vec::new();
    let mut console = String::new();
    for choice in &input.starts {
        console.push_str(&starts_text(&problem.robot, choice));
    }
    for (run, series) in runs.iter().zip(&input.runs) {
        let csvs = run.csv_files(&problem.robot)?;
        let paths: Vec<PathBuf> = csvs.iter().map(|file| dir.join(&file.name)).collect();
        let summary = RunSummary::of(series, &problem.robot);
        console.push_str(&run_text(&problem.robot, &series.controller, &summary, &paths));
        console.push_str(&step_text(&run.trajectory, &summary));
        if let Some(failure) = &run.failure {
            let cause = if failure.cause.is_empty() { String::new() } else { format!("; blocked {}", failure.cause) };
            console.push_str(&format!("  FAILED          {}{cause}\n", failure.reason));
        }
        files.extend(csvs);
        files.extend(export_files(run, &problem.robot, export)?);
    }
    if let Some(bound) = &input.bound {
        for line in bound_lines(bound, problem.robot.length_unit.symbol(), &input.runs) {
            console.push_str(&format!("  {line}\n"));
        }
    }
    files.push(OutputFile { name: "report.md".into(), contents: render_markdown(&input)?.into_bytes() });
    files.push(OutputFile { name: "report.html".into(), contents: render_html(&input)?.into_bytes() });
    Ok(Rendered { dir: dir.to_path_buf(), files, console })
}

/// The report's account of how `selection` chose its controller's start.
pub(super) fn start_choice(selection: &StartSelection) -> StartChoice {
    StartChoice {
        controller: selection.controller.to_string(),
        candidates: selection
            .candidates
            .iter()
            .map(|run| StartOption {
                label: run.candidate.label.clone(),
                start_manipulability: run.candidate.manipulability,
                run: match &run.outcome {
                    Ok(f) => Ok(StartRunFigures {
                        min_manipulability: f.min_manipulability,
                        min_step: f.min_step,
                        min_time: f.min_time,
                        max_position_error: f.max_position_error,
                        max_orientation_error: f.max_orientation_error,
                        smoothed_duration: f.smoothed_duration,
                        smoothing_failed: f.smoothing_failure.is_some(),
                        broken_bound: f.broken_bound.clone(),
                    }),
                    Err(failure) => Err(failure.short()),
                },
            })
            .collect(),
        chosen: selection.chosen,
        greedy: selection.greedy,
        gain_over_greedy: selection.gain_over_greedy(),
    }
}

/// Every `*.toml` file in `dir` that holds a problem with a seam, by file stem, in name order.
/// A file that is not a valid problem is an error (naming it), not skipped.
fn problems_with_seam(dir: &Path) -> anyhow::Result<Vec<(String, Problem)>> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("{}: cannot read directory", dir.display()))?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.with_context(|| format!("{}: cannot read directory", dir.display()))?.path();
        if path.extension().is_some_and(|e| e == "toml") && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    let mut problems = Vec::new();
    for path in paths {
        let problem = Problem::from_file(&path)?;
        if problem.seam.is_some() {
            let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            problems.push((stem, problem));
        }
    }
    anyhow::ensure!(!problems.is_empty(), "{}: no problem file with a [seam] in this directory", dir.display());
    Ok(problems)
}
