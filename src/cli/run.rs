//! `rp-planner run`: follow the problem's seam with one controller (or all), smooth the result
//! and write the per-step and the smoothed CSV.

use std::path::{Path, PathBuf};

use rp_planner::controller::ControllerKind;
use rp_planner::export::{ExportFormat, export_files};
use rp_planner::output::{OutputSet, check_output_dir};
use rp_planner::pipeline::{PlannedRun, plan_and_smooth_with_progress};
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin, StartRule};
use rp_planner::report::{RunSeries, RunSummary, starts_text};
use rp_planner::start_rule::{CandidateSmoothing, with_chosen_start};
use rp_planner::smoothing::SmoothingStep;
use rp_planner::{Error, Problem};

use super::progress::StepProgress;
use super::signals;
use super::summary::{run_text, step_text};

/// Which controller(s) to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerChoice {
    /// Plain pseudo-inverse, `qd = J⁺ v`.
    Pinv,
    /// The paper's gradient projection (eq. 31–35).
    Projection,
    /// One Clarabel QP per step.
    Qp,
    /// The QP following a global plan of the whole seam (plans first: seconds).
    Global,
    /// pinv, projection and qp, one CSV each.
    All,
}

impl ControllerChoice {
    fn kinds(self) -> Vec<ControllerKind> {
        match self {
            Self::Pinv => vec![ControllerKind::Pinv],
            Self::Projection => vec![ControllerKind::Projection],
            Self::Qp => vec![ControllerKind::Qp],
            Self::Global => vec![ControllerKind::Global],
            Self::All => ControllerKind::ALL.to_vec(),
        }
    }
}

/// Arguments of `rp-planner run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Problem file (TOML) with [seam] and [start]; the built-in paper example 1 when omitted.
    problem: Option<PathBuf>,
    /// The controller to run.
    #[arg(long, value_enum, default_value_t = ControllerChoice::Qp)]
    controller: ControllerChoice,
    /// Directory for `<controller>.csv` and `<controller>_smoothed.csv` (created if needed).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Skip the jerk-limited smoothing (no `<controller>_smoothed.csv`).
    #[arg(long)]
    no_smooth: bool,
    /// Also write the smoothed trajectory for a robot controller (`ros-json`:
    /// `<controller>_smoothed.json`, a ROS JointTrajectory).
    #[arg(long, value_enum, conflicts_with = "no_smooth")]
    export: Option<ExportFormat>,
}

/// Runs `run`: every trajectory is computed and smoothed, and every CSV rendered, before any
/// file is written, and the files are written as one [`OutputSet`] (all or none), so a run
/// that fails to plan leaves no CSV behind. A smoothing failure does not discard the raw
/// trajectory: its CSV is written, the summary says where smoothing failed, no (and no stale)
/// `<controller>_smoothed.csv` is left, and the command then fails with that error.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    check_output_dir(&args.out)?;
    let problem = match &args.problem {
        Some(path) => Problem::from_file(path)?,
        None => Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM))?,
    };
    super::warn_about(&problem);
    let kinds = args.controller.kinds();
    let steps = problem.seam.as_ref().map_or(0, |seam| seam.step_count() as u64 + 1);
    let progress = StepProgress::new(steps * kinds.len() as u64)?;
    let mut start_texts = Vec::with_capacity(kinds.len());
    let planned = kinds
        .into_iter()
        .map(|kind| {
            let label = kind.to_string();
            // A `best_run` start is chosen per controller; the run then starts there.
            if problem.start.as_ref().is_some_and(StartRule::chosen_by_run) {
                progress.say(format!("{label}: choosing the start (best_run)"));
            }
            let (run_problem, selection) = with_chosen_start(&problem, kind, CandidateSmoothing::TiesOnly)?;
            start_texts.push(selection.map_or_else(String::new, |s| starts_text(&problem.robot, &super::compare::start_choice(&s))));
            let planned = plan_and_smooth_with_progress(&run_problem, kind, !args.no_smooth, &mut progress.stages(&label));
            progress.finish_run(steps);
            planned
        })
        .collect::<Result<Vec<PlannedRun>, _>>();
    progress.clear();
    let planned = planned?;
    let (runs, failures): (Vec<_>, Vec<_>) = planned.into_iter().map(PlannedRun::into_run).unzip();
    let mut outputs = OutputSet::new();
    let mut console = String::new();
    for ((run, failure), start_text) in runs.iter().zip(&failures).zip(&start_texts) {
        console.push_str(start_text);
        let mut files = run.csv_files(&problem.robot)?;
        files.extend(export_files(run, &problem.robot, args.export)?);
        let paths = outputs.write_files(&args.out, files);
        let summary = RunSummary::of(&RunSeries::from_run(run, &problem.robot), &problem.robot);
        console.push_str(&run_text(&problem.robot, run.trajectory.controller.name(), &summary, &paths));
        console.push_str(&step_text(&run.trajectory, &summary));
        if let Some(error) = failure {
            let smoothed = args.out.join(format!("{}_smoothed.csv", run.trajectory.controller));
            console.push_str(&smoothing_failure_text(&problem, error, &smoothed));
            outputs.remove(smoothed.with_extension("json"));
            outputs.remove(smoothed);
        }
    }
    signals::commit(outputs)?;
    print!("{console}");
    match failures.into_iter().flatten().next() {
        Some(error) => Err(error.into()),
        None => Ok(()),
    }
}

/// The line saying that smoothing failed, where, and what was (not) written.
fn smoothing_failure_text(problem: &Problem, error: &Error, path: &Path) -> String {
    let inner = match error {
        Error::Run { error, .. } => error.as_ref(),
        other => other,
    };
    let at = match inner {
        Error::Smoothing { step: SmoothingStep::Output(i), .. } => {
            format!(" (t = {:.3} s)", *i as f64 * problem.smoothing.output_period)
        }
        _ => String::new(),
    };
    format!(
        "  smoothing       FAILED{at}: {inner}; {} not written, the raw trajectory above is complete\n",
        path.display()
    )
}
