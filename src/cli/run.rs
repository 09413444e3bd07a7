//! `rp-planner run`: follow the problem's seam with one controller (or all), smooth the result
//! and write the per-step and the smoothed CSV.

use std::path::PathBuf;

use rp_planner::controller::ControllerKind;
use rp_planner::output::write_files;
use rp_planner::pipeline::{ControllerRun, run_controller};
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin};
use rp_planner::report::{RunSeries, RunSummary};
use rp_planner::Problem;

use super::summary::run_text;

/// Which controller(s) to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerChoice {
    /// Plain pseudo-inverse, `qd = J⁺ v`.
    Pinv,
    /// The paper's gradient projection (eq. 31–35).
    Projection,
    /// One Clarabel QP per step.
    Qp,
    /// All three, one CSV each.
    All,
}

impl ControllerChoice {
    fn kinds(self) -> Vec<ControllerKind> {
        match self {
            Self::Pinv => vec![ControllerKind::Pinv],
            Self::Projection => vec![ControllerKind::Projection],
            Self::Qp => vec![ControllerKind::Qp],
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
}

/// Runs `run`: every trajectory is computed and smoothed before any file is written, and each
/// file is written atomically, so a failed run leaves no CSV behind.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let problem = match &args.problem {
        Some(path) => Problem::from_file(path)?,
        None => Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM))?,
    };
    let runs = args
        .controller
        .kinds()
        .into_iter()
        .map(|kind| run_controller(&problem, kind, !args.no_smooth))
        .collect::<Result<Vec<ControllerRun>, _>>()?;
    let files = runs.iter().map(|run| run.csv_files(&problem.robot)).collect::<Result<Vec<_>, _>>()?;
    for (run, files) in runs.iter().zip(&files) {
        let paths = write_files(&args.out, files)?;
        let summary = RunSummary::of(&RunSeries::from_run(run, &problem.robot), &problem.robot);
        print!("{}", run_text(&problem.robot, run.trajectory.controller.name(), &summary, &paths));
    }
    Ok(())
}
