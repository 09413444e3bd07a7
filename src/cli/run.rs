//! `rp-planner run`: follow the problem's seam with one controller (or all), smooth the result
//! and write the per-step and the smoothed CSV.

use std::path::{Path, PathBuf};

use rp_planner::controller::ControllerKind;
use rp_planner::export::{ExportFormat, export_files};
use rp_planner::output::{OutputSet, check_output_dir};
use rp_planner::pipeline::{RunOptions, RunOutcome, run_controller};
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin};
use rp_planner::report::{RunSeries, RunSummary, starts_text};
use rp_planner::smoothing::SmoothingStep;
use rp_planner::start_rule::CandidateSmoothing;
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
    let run_problem = problem.run_problem()?;
    let kinds = args.controller.kinds();
    let steps = run_problem.seam.step_count() as u64 + 1;
    let progress = StepProgress::new(steps * kinds.len() as u64)?;
    // A `best_run` start is chosen per controller, smoothing only the candidates that tie.
    let options = RunOptions { smooth: !args.no_smooth, candidates: CandidateSmoothing::TiesOnly };
    let outcomes = kinds
        .into_iter()
        .map(|kind| {
            let outcome = run_controller(&run_problem, kind, options, &mut progress.stages(&kind.to_string()));
            progress.finish_run(steps);
            match outcome {
                // A run that fails part-way writes nothing: its failure is the command's.
                Ok(RunOutcome { run, error: Some(error), .. }) if run.failure.is_some() => Err(error),
                other => other,
            }
        })
        .collect::<Result<Vec<RunOutcome>, _>>();
    progress.clear();
    let outcomes = outcomes?;
    let mut outputs = OutputSet::new();
    let mut console = String::new();
    for outcome in &outcomes {
        let run = &outcome.run;
        if let Some(selection) = &outcome.selection {
            console.push_str(&starts_text(&problem.robot, &super::compare::start_choice(selection)));
        }
        let mut files = run.csv_files(&problem.robot)?;
        files.extend(export_files(run, &problem.robot, args.export)?);
        let paths = outputs.write_files(&args.out, files);
        let summary = RunSummary::of(&RunSeries::from_run(run, &problem.robot), &problem.robot);
        console.push_str(&run_text(&problem.robot, run.trajectory.controller.name(), &summary, &paths));
        console.push_str(&step_text(&run.trajectory, &summary));
        // The only error left is a smoothing failure: the raw trajectory is complete.
        if let Some(error) = &outcome.error {
            let smoothed = args.out.join(format!("{}_smoothed.csv", run.trajectory.controller));
            console.push_str(&smoothing_failure_text(&problem, error, &smoothed));
            outputs.remove(smoothed.with_extension("json"));
            outputs.remove(smoothed);
        }
    }
    signals::commit(outputs)?;
    print!("{console}");
    match outcomes.into_iter().find_map(|outcome| outcome.error) {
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
