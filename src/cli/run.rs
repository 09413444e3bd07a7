//! `rp-planner run`: follow the problem's seam with one controller (or all), smooth the result
//! and write the per-step and the smoothed CSV.

use std::fmt::Write as _;
use std::path::PathBuf;

use rp_planner::controller::ControllerKind;
use rp_planner::kinematics::JointKind;
use rp_planner::output::{check_output_dir, create_output_dir, write_atomically};
use rp_planner::pipeline::{PlannedRun, SmoothedRun, SmoothingOutcome, plan_and_smooth};
use rp_planner::planner::SINGULAR_TOLERANCE;
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin};
use rp_planner::smoothing::{SmoothingStep, write_smoothed_csv};
use rp_planner::trajectory::Violations;
use rp_planner::{Error, Problem, Robot, Summary, Trajectory};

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
/// file is written atomically, so a run that fails to plan leaves no CSV behind. A smoothing
/// failure does not discard the raw trajectory: its CSV is written, the summary says where
/// smoothing failed, no (and no stale) `<controller>_smoothed.csv` is left, and the command
/// then fails with that error.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    check_output_dir(&args.out)?;
    let problem = match &args.problem {
        Some(path) => Problem::from_file(path)?,
        None => Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM))?,
    };
    let runs = args
        .controller
        .kinds()
        .into_iter()
        .map(|kind| plan_and_smooth(&problem, kind, !args.no_smooth))
        .collect::<Result<Vec<PlannedRun>, _>>()?;
    create_output_dir(&args.out)?;
    let unit = problem.robot.length_unit;
    let mut smoothing_failure = None;
    for run in runs {
        let trajectory = &run.trajectory;
        let path = args.out.join(format!("{}.csv", trajectory.controller));
        write_atomically(&path, |out| trajectory.write_csv(&problem.robot, out))?;
        let summary = trajectory.summary(&problem.robot);
        print!("{}", summary_text(&problem, trajectory, &summary, &path));
        let smoothed_path = args.out.join(format!("{}_smoothed.csv", trajectory.controller));
        match run.smoothing {
            SmoothingOutcome::Skipped => {}
            SmoothingOutcome::Smoothed(smoothed) => {
                write_atomically(&smoothed_path, |out| {
                    write_smoothed_csv(out, &smoothed.trajectory, &smoothed.metrics.seam_deviation, unit)
                })?;
                print!("{}", smoothing_text(&problem.robot, &smoothed, &smoothed_path));
            }
            SmoothingOutcome::Failed(error) => {
                remove_stale(&smoothed_path)?;
                print!("{}", smoothing_failure_text(&problem, &error, &smoothed_path));
                smoothing_failure.get_or_insert(error);
            }
        }
    }
    match smoothing_failure {
        Some(error) => Err(error.into()),
        None => Ok(()),
    }
}

/// Removes `path` if it exists: a smoothed CSV from an earlier run must not pass for this one's.
fn remove_stale(path: &std::path::Path) -> Result<(), Error> {
    match std::fs::remove_file(path) {
        Err(source) if source.kind() != std::io::ErrorKind::NotFound => {
            Err(Error::Io { path: path.to_path_buf(), action: "cannot remove stale file", source })
        }
        _ => Ok(()),
    }
}

/// The line saying that smoothing failed, where, and what was (not) written.
fn smoothing_failure_text(problem: &Problem, error: &Error, path: &std::path::Path) -> String {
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

/// The lines on what smoothing cost.
fn smoothing_text(robot: &Robot, smoothed: &SmoothedRun, path: &std::path::Path) -> String {
    let unit = robot.length_unit.symbol();
    let m = &smoothed.metrics;
    let usage = &m.limit_usage;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "  smoothed        {} samples every {} s, {:.3} s (+{:.3} s), written to {}",
        smoothed.trajectory.samples.len(),
        smoothed.trajectory.output_period,
        m.smoothed_duration,
        m.added_duration,
        path.display()
    );
    let _ = writeln!(
        out,
        "  deviation       from seam {:.3e} {unit}, from raw path {:.3e} {unit}, orientation {:.3e} rad",
        m.max_seam_deviation, m.max_raw_path_deviation, m.max_orientation_deviation
    );
    let _ = writeln!(
        out,
        "  limit usage     velocity {:.0} %, acceleration {:.0} %, jerk {:.0} % of the limits (peak over joints)",
        100.0 * usage.peak_velocity(),
        100.0 * usage.peak_acceleration(),
        100.0 * usage.peak_jerk()
    );
    out
}

/// The few lines printed per controller.
fn summary_text(
    problem: &Problem,
    trajectory: &Trajectory,
    summary: &Summary,
    path: &std::path::Path,
) -> String {
    let robot = &problem.robot;
    let unit = robot.length_unit.symbol();
    let steps = trajectory.records.len().saturating_sub(1);
    let duration = trajectory.records.last().map_or(0.0, |r| r.time);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {steps} steps, {duration:.3} s, written to {}",
        trajectory.controller,
        path.display()
    );
    let (w_min, w_min_step) = summary.min_manipulability;
    let (w_first, w_last) = summary.first_and_last_manipulability;
    let _ = writeln!(
        out,
        "  manipulability  min {w_min:.4} {unit}^3 at step {w_min_step}, mean {:.4}, start {w_first:.4}, end {w_last:.4}",
        summary.mean_manipulability
    );
    let _ = writeln!(
        out,
        "  tracking        max position error {:.3e} {unit}, max orientation error {:.3e} rad, max slack {:.3e}",
        summary.max_position_error, summary.max_orientation_error, summary.max_task_residual
    );
    let _ = writeln!(
        out,
        "  position limits {}",
        violations_text(robot, &summary.position_violations, "")
    );
    let _ = writeln!(
        out,
        "  rate limits     {}",
        violations_text(robot, &summary.rate_violations, "/s")
    );
    let (median, p99, max) = summary.solve_us;
    let _ = writeln!(
        out,
        "  step time       median {median:.2} us, p99 {p99:.2} us, max {max:.2} us"
    );
    let _ = writeln!(out, "  status          {}", outcomes_text(summary));
    if let Some((step, failure)) = summary.first_fallback {
        let _ = writeln!(
            out,
            "  QP fallback     {}, first at step {step} ({}): the pseudo-inverse step scaled into the rate and position bounds was used",
            step_count(summary.fallback_steps),
            failure.name()
        );
    }
    if let Some((step, sigma_min)) = summary.first_singular {
        let _ = writeln!(
            out,
            "  singular        {} with a singular Jacobian (sigma_min <= {SINGULAR_TOLERANCE:e} sigma_max), first at step {step} (sigma_min {sigma_min:.3e}): the lost direction was dropped (pinv, projection) or damped (qp)",
            step_count(summary.singular_steps)
        );
    }
    if summary.acceleration_relaxed_steps > 0 {
        let _ = writeln!(
            out,
            "  acceleration    {} dropped an acceleration bound",
            step_count(summary.acceleration_relaxed_steps)
        );
    }
    out
}

/// `1 step`, `2 steps`.
fn step_count(count: usize) -> String {
    if count == 1 { "1 step".to_string() } else { format!("{count} steps") }
}

/// How many steps had each outcome, e.g. `398 solved, 2 almost_solved`.
fn outcomes_text(summary: &Summary) -> String {
    let o = &summary.outcomes;
    let parts: Vec<String> = [("exact", o.exact), ("solved", o.solved), ("almost_solved", o.almost_solved), ("fallback", o.fallback)]
        .into_iter()
        .filter(|&(_, count)| count > 0)
        .map(|(name, count)| format!("{count} {name}"))
        .collect();
    if parts.is_empty() { "no steps".to_string() } else { parts.join(", ") }
}

/// "none", or the count, the worst excess and where it happened.
fn violations_text(robot: &Robot, violations: &Violations, per: &str) -> String {
    let Some((joint, step)) = violations.worst_at else {
        return "none exceeded".to_string();
    };
    let spec = &robot.joints[joint];
    let (worst, unit) = match spec.kind {
        JointKind::Revolute => (violations.worst.to_degrees(), "deg"),
        JointKind::Prismatic => (violations.worst, robot.length_unit.symbol()),
    };
    format!(
        "{} exceeded (joint, step) pairs; worst {worst:.4} {unit}{per} beyond, joint {} `{}` at step {step}",
        violations.count,
        joint + 1,
        spec.name
    )
}
