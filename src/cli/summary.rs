//! The few lines printed per controller by `run` and `compare`, from the report's figures
//! ([`RunSummary`]), so that the console and the reports agree.

use std::fmt::Write as _;
use std::path::PathBuf;

use rp_planner::controller::StepOutcome;
use rp_planner::kinematics::JointKind;
use rp_planner::controller::SINGULAR_TOLERANCE;
use rp_planner::report::{RunSummary, Violations};
use rp_planner::{Robot, Trajectory};

/// The lines on one run: its figures and, when it was smoothed, what smoothing cost. `files`
/// are the paths its CSVs (and exports, after the smoothed CSV) were written to.
pub fn run_text(robot: &Robot, controller: &str, summary: &RunSummary, files: &[PathBuf]) -> String {
    let unit = robot.length_unit.symbol();
    let s = summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{controller}: {} steps, {:.3} s, written to {}",
        s.steps,
        s.duration,
        files.first().map_or_else(String::new, |p| p.display().to_string())
    );
    let _ = writeln!(
        out,
        "  manipulability  min {:.4} {unit}^3 at step {}, mean {:.4}, start {:.4}, end {:.4}",
        s.min_manipulability, s.min_manipulability_step, s.mean_manipulability, s.start_manipulability, s.end_manipulability
    );
    let _ = writeln!(
        out,
        "  tracking        max position error {:.3e} {unit}, max orientation error {:.3e} rad, max task residual {:.3e}",
        s.max_position_error, s.max_orientation_error, s.max_task_residual
    );
    let _ = writeln!(out, "  position limits {}", violations_text(robot, &s.position_violations, ""));
    let _ = writeln!(out, "  rate limits     {}", violations_text(robot, &s.rate_violations, "/s"));
    if let Some(d) = &s.downhand {
        let reached = d.reached_step.map_or_else(|| "never within".to_string(), |k| format!("within from step {k}"));
        let held = if d.held() { "held" } else { "NOT held" };
        let _ = writeln!(
            out,
            "  downhand        bound {:.4} deg {held}: start {:.4} deg, {reached}, end {:.4} deg, {} steps outside not approaching",
            d.max_angle.to_degrees(), d.start_angle.to_degrees(), d.end_angle.to_degrees(), d.exceeded_steps.len()
        );
    }
    let _ = writeln!(
        out,
        "  step time       median {:.2} us, p99 {:.2} us, max {:.2} us",
        s.solve_us_median, s.solve_us_p99, s.solve_us_max
    );
    if let Some(m) = &s.smoothing {
        let _ = writeln!(
            out,
            "  smoothed        {} samples every {} s, {:.3} s (+{:.3} s), written to {}",
            m.samples,
            m.output_period,
            m.duration,
            m.added_duration,
            files.get(1).map_or_else(String::new, |p| p.display().to_string())
        );
        for export in files.iter().skip(2) {
            let _ = writeln!(out, "  exported        {}", export.display());
        }
        let _ = writeln!(
            out,
            "  deviation       from seam {:.3e} {unit}, from raw path {:.3e} {unit}, orientation {:.3e} rad",
            m.max_seam_deviation, m.max_raw_path_deviation, m.max_orientation_deviation
        );
        let _ = writeln!(
            out,
            "  limit usage     velocity {:.0} %, acceleration {:.0} %, jerk {:.0} % of the limits (peak over joints)",
            100.0 * m.peak_velocity_usage.value,
            100.0 * m.peak_acceleration_usage.value,
            100.0 * m.peak_jerk_usage.value
        );
    }
    out
}

/// "none exceeded", or the count, the worst excess and where it happened.
fn violations_text(robot: &Robot, violations: &Violations, per: &str) -> String {
    let Some(worst) = violations.worst() else {
        return "none exceeded".to_string();
    };
    let spec = &robot.joints[worst.joint];
    let (amount, unit) = match spec.kind {
        JointKind::Revolute => (worst.worst.to_degrees(), "deg"),
        JointKind::Prismatic => (worst.worst, robot.length_unit.symbol()),
    };
    format!(
        "exceeded at {} steps; worst {amount:.4} {unit}{per} past its {}, joint {} `{}` at step {}",
        violations.steps,
        worst.bound.name(),
        worst.joint + 1,
        spec.name,
        worst.worst_step
    )
}

/// `1 step`, `2 steps`.
fn step_count(count: usize) -> String {
    if count == 1 { "1 step".to_string() } else { format!("{count} steps") }
}

/// The lines on how the steps went: how many had each outcome (from `trajectory`), and from
/// its `summary` the first QP fallback and why, the steps that dropped an acceleration bound,
/// and those whose Jacobian was singular.
pub fn step_text(trajectory: &Trajectory, summary: &RunSummary) -> String {
    let mut counts = [("exact", 0), ("solved", 0), ("almost_solved", 0), ("fallback", 0)];
    for status in trajectory.records.iter().filter_map(|record| record.status) {
        let index = match status.outcome {
            StepOutcome::Exact => 0,
            StepOutcome::Solved => 1,
            StepOutcome::AlmostSolved => 2,
            StepOutcome::Fallback(_) => 3,
        };
        counts[index].1 += 1;
    }
    let outcomes: Vec<String> =
        counts.iter().filter(|(_, n)| *n > 0).map(|(name, n)| format!("{n} {name}")).collect();
    let mut out = String::new();
    let _ = writeln!(out, "  status          {}", if outcomes.is_empty() { "no steps".to_string() } else { outcomes.join(", ") });
    let s = summary;
    if let (Some(step), Some((failure, _))) = (s.fallback_steps.first(), s.fallback_failures.first()) {
        let _ = writeln!(
            out,
            "  QP fallback     {}, first at step {step} ({failure}): the pseudo-inverse step scaled into the rate and position bounds was used",
            step_count(s.fallback_steps.len())
        );
    }
    if let Some(step) = s.acceleration_relaxed_steps.first() {
        let _ = writeln!(
            out,
            "  acceleration    bound dropped at {}, first at step {step}: the rate and position bounds alone could not be met with it",
            step_count(s.acceleration_relaxed_steps.len())
        );
    }
    if let Some(&step) = s.singular_steps.first() {
        let sigma_min = trajectory.records[step].sigma_min;
        let _ = writeln!(
            out,
            "  singular        {} with a singular Jacobian (sigma_min <= {SINGULAR_TOLERANCE:e} sigma_max), first at step {step} (sigma_min {sigma_min:.3e}): the lost direction was dropped (pinv, projection) or damped (qp)",
            step_count(s.singular_steps.len())
        );
    }
    out
}
