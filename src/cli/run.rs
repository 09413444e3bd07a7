//! `rp-planner run`: follow the problem's seam with one controller (or all) and write the
//! per-step CSV.

use std::fmt::Write as _;
use std::path::PathBuf;

use rp_planner::controller::ControllerKind;
use rp_planner::kinematics::JointKind;
use rp_planner::output::{create_output_dir, write_atomically};
use rp_planner::problem::{DEFAULT_RUN_PROBLEM, Origin};
use rp_planner::trajectory::Violations;
use rp_planner::{Problem, Robot, Summary, Trajectory, plan};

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
    /// Directory for `<controller>.csv` (created if needed).
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

/// Runs `run`: every trajectory is computed before any file is written, and each file is
/// written atomically, so a failed run leaves no CSV behind.
pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let problem = match &args.problem {
        Some(path) => Problem::from_file(path)?,
        None => Problem::load(Origin::Builtin(DEFAULT_RUN_PROBLEM))?,
    };
    let trajectories = args
        .controller
        .kinds()
        .into_iter()
        .map(|kind| plan(&problem, kind))
        .collect::<Result<Vec<Trajectory>, _>>()?;
    create_output_dir(&args.out)?;
    for trajectory in &trajectories {
        let path = args.out.join(format!("{}.csv", trajectory.controller));
        write_atomically(&path, |out| trajectory.write_csv(&problem.robot, out))?;
        let summary = trajectory.summary(&problem.robot);
        print!("{}", summary_text(&problem, trajectory, &summary, &path));
    }
    Ok(())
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
    if summary.fallback_steps > 0 || summary.acceleration_relaxed_steps > 0 {
        let _ = writeln!(
            out,
            "  flagged         {} QP fallback steps, {} steps with an acceleration bound dropped",
            summary.fallback_steps, summary.acceleration_relaxed_steps
        );
    }
    out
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
